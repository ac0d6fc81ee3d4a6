// Catalogue objects that are hard for a planar recogniser, drawn from a caller's seeded generator:
// low-texture pictures with few corners, and look-alike variants that share part of a picture.
#ifndef RECOGNITION_BENCH_HARD_OBJECTS_H_
#define RECOGNITION_BENCH_HARD_OBJECTS_H_

#include <random>

#include <opencv2/core/mat.hpp>

namespace bench {

// `stars` small Gaussian dots of random size and brightness on a dark background (CV_8UC1).
cv::Mat StarField(cv::Size size, int stars, std::mt19937& rng);

// `blobs` overlapping discs of random gray on mid-gray, blurred until no edge is sharp (CV_8UC1).
cv::Mat SoftBlobs(cv::Size size, int blobs, std::mt19937& rng);

// Where a look-alike variant differs from its original.
enum class Side { kLeft, kRight, kTop, kBottom };

// `p` with a band entering from `side` replaced by the same pixels of `q` (scaled to cover p and
// centre-cropped, so it is not distorted). The band is 1 - `shared` of p's area, so the variant
// keeps `shared` of p unchanged. Both CV_8UC1.
cv::Mat LookalikeVariant(const cv::Mat& p, const cv::Mat& q, double shared, Side side);

}  // namespace bench

#endif  // RECOGNITION_BENCH_HARD_OBJECTS_H_
