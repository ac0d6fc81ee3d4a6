// A seeded picture with almost no corners for the planar tests: soft overlapping discs of random
// gray on mid-gray, blurred until no edge is sharp. Same seed, same picture.
#ifndef RECOGNITION_TESTS_VISION_PLANAR_SOFT_DISCS_H_
#define RECOGNITION_TESTS_VISION_PLANAR_SOFT_DISCS_H_

#include <cstdint>
#include <random>

#include <opencv2/core/mat.hpp>
#include <opencv2/imgproc.hpp>

namespace vision {

inline cv::Mat SoftDiscs(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> gray(20, 235), x(0, width - 1), y(0, height - 1), r(5, 16);
  cv::Mat img(height, width, CV_8UC1, cv::Scalar(128));
  for (int i = 0; i < 50; ++i) cv::circle(img, cv::Point(x(rng), y(rng)), r(rng), gray(rng), -1);
  cv::GaussianBlur(img, img, cv::Size(), 4);
  return img;
}

}  // namespace vision

#endif  // RECOGNITION_TESTS_VISION_PLANAR_SOFT_DISCS_H_
