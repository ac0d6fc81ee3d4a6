// Harris corners in a Gaussian scale space with characteristic-scale selection (Harris-Laplace,
// Mikolajczyk and Schmid 2001), the interest points of Kim and Kweon section III-B; and blobs,
// extrema of the scale-normalised Laplacian in space and scale (Lindeberg 1998), for objects whose
// texture has few corners (dots, soft shapes, blurred prints).
#ifndef RECOGNITION_VISION_PLANAR_SCALE_SPACE_H_
#define RECOGNITION_VISION_PLANAR_SCALE_SPACE_H_

#include <limits>
#include <vector>

#include <opencv2/core/mat.hpp>

namespace vision {

struct ScaleSpaceOptions {
  int levels_per_octave = 3;
  double first_sigma = 2.0;     // integration scale of level 0, octave pixels
  double derivation_ratio = 0.7; // derivation scale / integration scale
  double harris_k = 0.04;
  double min_response = 1e-7;   // scale-normalised Harris response on [0, 1] intensities
  int min_octave_size = 24;     // octaves stop when the short side would be smaller
  double min_blob_response = 0.03;  // |sigma_D^2 (Lxx + Lyy)| on [0, 1] intensities
  double max_blob_edge_ratio = 10;  // principal curvature ratio above which a blob is an edge
  // Inputs of at most this many pixels get an octave -1, the input doubled (Lowe 2004): corners
  // at integration scales from first_sigma / 2 input pixels. 0: never.
  double upsample_max_pixels = 0;
};

struct ScaleKeypoint {
  float x = 0;      // input pixels
  float y = 0;
  float sigma = 0;  // integration scale, input pixels
  float response = 0;
  int octave = 0;
  int level = 0;
};

// How many blobs ScaleSpace::DetectBlobs keeps, strongest first: at most `max_blobs` in all and
// `max_per_cell` in each square of `cell_size` input pixels (cells from the image's top left).
struct BlobBudget {
  int max_blobs = std::numeric_limits<int>::max();
  int max_per_cell = std::numeric_limits<int>::max();
  int cell_size = 64;
};

// The smoothed octave images descriptors sample from, and the corners found in them.
class ScaleSpace {
 public:
  // `gray` is CV_8UC1 and non-empty.
  ScaleSpace(const cv::Mat& gray, const ScaleSpaceOptions& options = {});

  // Octaves run from first_octave() (-1 when the input was doubled, else 0) to end_octave() - 1.
  int first_octave() const { return first_octave_; }
  int end_octave() const { return first_octave_ + static_cast<int>(levels_.size()); }
  int octaves() const { return static_cast<int>(levels_.size()); }
  // The octave's image smoothed at the level's derivation scale, CV_32F in [0, 1].
  const cv::Mat& image(int octave, int level) const {
    return levels_[octave - first_octave_][level + 1];
  }
  // Octave `octave`'s pixel j is input pixel 2^octave * j: each octave keeps every second pixel of
  // the one below (cv::resize with INTER_NEAREST keeps pixel 2j), and octave -1 doubles the input
  // by that rule, so the grids share their origin.
  static double ToInput(double octave_coordinate, int octave);
  static double ToOctave(double input_coordinate, int octave);
  // Integration scale of `level` in octave pixels.
  double sigma(int level) const;
  // Derivation scale of `level` in octave pixels: the blur of image(octave, level).
  double derivation(int level) const;

  // Corners that are spatial maxima of the Harris measure and maxima of the normalised Laplacian over
  // neighbouring levels, strongest first, at most `max_keypoints`, at least `border` input pixels times
  // their sigma inside the image.
  std::vector<ScaleKeypoint> DetectCorners(int max_keypoints, double border) const;

  // Blobs: extrema (either sign) of the scale-normalised Laplacian over the 3x3x3 neighbourhood in
  // space and neighbouring levels, at least min_blob_response strong and not elongated along an
  // edge (Hessian ratio test, Lowe 2004), strongest first within `budget`, at least `border` sigmas
  // inside the image. A blob that repeats a stronger one or a point of `taken` (the same place,
  // within half the smaller scale, at a neighbouring scale) is left out. `sigma` is the level's
  // integration scale, as for corners, so both kinds are described alike.
  std::vector<ScaleKeypoint> DetectBlobs(const BlobBudget& budget, double border,
                                         const std::vector<ScaleKeypoint>& taken = {}) const;

 private:
  ScaleSpaceOptions options_;
  int first_octave_ = 0;
  // Per octave from first_octave_, levels -1 .. levels_per_octave (one extra on each side for scale selection).
  std::vector<std::vector<cv::Mat>> levels_;
};

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_SCALE_SPACE_H_
