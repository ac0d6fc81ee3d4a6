// Affine view simulation (ASIFT, Morel and Yu 2009): the model image as a camera tilted away from
// its plane would see it, so that learning can add the features of views the detector and the
// Zernike disk are not invariant to. Internal to vision/: LearnPlanarModel uses it.
#ifndef RECOGNITION_VISION_PLANAR_VIEW_SIMULATION_H_
#define RECOGNITION_VISION_PLANAR_VIEW_SIMULATION_H_

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include "vision/planar/planar_model.h"

namespace vision {

struct SimulatedView {
  cv::Mat gray;         // CV_8UC1, the whole model visible
  cv::Mat inside;       // CV_32F, same size: distance (view pixels) to the nearest non-model pixel
  cv::Matx23d to_view;  // model pixels -> view pixels
  cv::Matx23d to_model; // view pixels -> model pixels
  double tilt = 1;      // the view compresses the model by this factor along one direction
};

// The view of `gray` (CV_8UC1) compressed by `tilt` (>= 1) along the model direction at
// `direction_deg` (0 = the model's x axis, counter-clockwise on screen): the model turned by
// direction_deg, blurred along x against aliasing (sigma kAntiAliasing * sqrt(tilt^2 - 1), as
// ASIFT does), then shrunk by `tilt` along x. A camera at latitude theta sees tilt 1 / cos(theta)
// up to perspective.
SimulatedView SimulateTilt(const cv::Mat& gray, double tilt, double direction_deg);

// Maps a point by an affine matrix.
Point2d ApplyAffine(const cv::Matx23d& a, double x, double y);

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_VIEW_SIMULATION_H_
