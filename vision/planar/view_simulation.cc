#include "vision/planar/view_simulation.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

// Anti-aliasing blur before shrinking by t along one axis: sigma = kAntiAliasing sqrt(t^2 - 1)
// (Morel and Yu 2009 use 0.8: the input is taken to carry blur 0.8, the view must carry 0.8 too).
constexpr double kAntiAliasing = 0.8;

cv::Matx33d ToMatx33(const cv::Matx23d& a) {
  return cv::Matx33d(a(0, 0), a(0, 1), a(0, 2), a(1, 0), a(1, 1), a(1, 2), 0, 0, 1);
}

}  // namespace

Point2d ApplyAffine(const cv::Matx23d& a, double x, double y) {
  return {a(0, 0) * x + a(0, 1) * y + a(0, 2), a(1, 0) * x + a(1, 1) * y + a(1, 2)};
}

SimulatedView SimulateTilt(const cv::Mat& gray, double tilt, double direction_deg) {
  SimulatedView view;
  view.tilt = std::max(1.0, tilt);
  // 1. Turn the model so the compressed direction becomes x, on a canvas that holds all of it.
  const double a = direction_deg * CV_PI / 180;
  const double c = std::cos(a), s = std::sin(a);
  const double w = gray.cols, h = gray.rows;
  const int turned_w = std::max(1, static_cast<int>(std::ceil(std::abs(w * c) + std::abs(h * s))));
  const int turned_h = std::max(1, static_cast<int>(std::ceil(std::abs(w * s) + std::abs(h * c))));
  // Model direction (c, -s) on screen (counter-clockwise, y down) goes to +x: x' = c x - s y.
  cv::Matx23d turn(c, -s, 0, s, c, 0);
  const double cx = (w - 1) / 2, cy = (h - 1) / 2;
  const Point2d centre = ApplyAffine(turn, cx, cy);
  turn(0, 2) = (turned_w - 1) / 2.0 - centre.x;
  turn(1, 2) = (turned_h - 1) / 2.0 - centre.y;
  cv::Mat turned, mask;
  // Replicated borders keep the canvas outside the model free of strong edges; no feature there is
  // kept anyway (`inside`).
  cv::warpAffine(gray, turned, turn, cv::Size(turned_w, turned_h), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  cv::warpAffine(cv::Mat(gray.size(), CV_8UC1, cv::Scalar(255)), mask, turn,
                 cv::Size(turned_w, turned_h), cv::INTER_NEAREST, cv::BORDER_CONSTANT, 0);
  // 2. Blur along x, then shrink x by the tilt.
  const int shrunk_w = std::max(1, static_cast<int>(std::lround(turned_w / view.tilt)));
  if (view.tilt > 1) {
    const double sigma = kAntiAliasing * std::sqrt(view.tilt * view.tilt - 1);
    const cv::Mat kernel = cv::getGaussianKernel(2 * static_cast<int>(std::ceil(3 * sigma)) + 1,
                                                 sigma, CV_32F);
    cv::Mat smooth;
    turned.convertTo(smooth, CV_32F);
    cv::sepFilter2D(smooth, smooth, CV_32F, kernel, cv::Mat::ones(1, 1, CV_32F), cv::Point(-1, -1),
                    0, cv::BORDER_REPLICATE);
    cv::resize(smooth, smooth, cv::Size(shrunk_w, turned_h), 0, 0, cv::INTER_LINEAR);
    smooth.convertTo(view.gray, CV_8U);
    cv::resize(mask, mask, cv::Size(shrunk_w, turned_h), 0, 0, cv::INTER_NEAREST);
  } else {
    view.gray = turned;
  }
  // cv::resize maps pixel centres x -> (x + 0.5) sx - 0.5.
  const double sx = static_cast<double>(shrunk_w) / turned_w;
  const cv::Matx33d shrink(sx, 0, 0.5 * sx - 0.5, 0, 1, 0, 0, 0, 1);
  const cv::Matx33d to_view = shrink * ToMatx33(turn);
  const cv::Matx33d to_model = to_view.inv();
  view.to_view = cv::Matx23d(to_view.val);
  view.to_model = cv::Matx23d(to_model.val);
  // Distance to the nearest pixel outside the model, the canvas border counting as outside.
  cv::Mat padded;
  cv::copyMakeBorder(mask, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, 0);
  cv::Mat distance;
  cv::distanceTransform(padded, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  view.inside = distance(cv::Rect(1, 1, mask.cols, mask.rows)).clone();
  return view;
}

}  // namespace vision
