#include "bench/views_scenes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

namespace bench {
namespace {

// Saddle mark: tanh(u / edge) tanh(v / edge) under a Gaussian window of sigma kMarkWindow, so its
// only corner is the centre (no sharp outer corners for Harris to find).
constexpr double kMarkEdge = 0.8;
constexpr double kMarkWindow = 3.5;
constexpr int kMarkRadius = 11;  // pixels drawn around the centre (3 window sigmas)
constexpr double kBackdrop = 150;
constexpr double kTextureAmplitude = 25;
constexpr int kTextureCell = 24;  // backdrop texture: random levels on this grid, cubic-resampled

Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Vector3d d(n(rng), n(rng), n(rng));
  return d.normalized();
}

// camera_from_object for a camera at `distance` along `d` looking at the origin, rolled, with the
// object's centre moved `offset` (normalised image units) off the optical axis.
vision::SE3 Camera(const Eigen::Vector3d& d, double roll, double distance,
                   const Eigen::Vector2d& offset) {
  return vision::SE3(vision::LookAtRotation(d, roll),
                     distance * Eigen::Vector3d(offset.x(), offset.y(), 1));
}

void DrawMark(cv::Mat& image, const Eigen::Vector2d& at, double angle, double contrast) {
  const double c = std::cos(angle), s = std::sin(angle);
  const int x0 = static_cast<int>(std::lround(at.x())), y0 = static_cast<int>(std::lround(at.y()));
  for (int y = std::max(0, y0 - kMarkRadius); y <= std::min(image.rows - 1, y0 + kMarkRadius);
       ++y) {
    float* row = image.ptr<float>(y);
    for (int x = std::max(0, x0 - kMarkRadius); x <= std::min(image.cols - 1, x0 + kMarkRadius);
         ++x) {
      const double dx = x - at.x(), dy = y - at.y();
      const double u = c * dx + s * dy, v = -s * dx + c * dy;
      const double window = std::exp(-(dx * dx + dy * dy) / (2 * kMarkWindow * kMarkWindow));
      row[x] += static_cast<float>(contrast * std::tanh(u / kMarkEdge) * std::tanh(v / kMarkEdge) *
                                   window);
    }
  }
}

cv::Mat Backdrop(const ViewsSceneOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<float> level(-1, 1);
  cv::Mat coarse(o.height / kTextureCell + 2, o.width / kTextureCell + 2, CV_32F);
  for (int y = 0; y < coarse.rows; ++y)
    for (int x = 0; x < coarse.cols; ++x) coarse.at<float>(y, x) = level(rng);
  cv::Mat image;
  cv::resize(coarse, image, cv::Size(o.width, o.height), 0, 0, cv::INTER_CUBIC);
  image = image * kTextureAmplitude + kBackdrop;
  return image;
}

}  // namespace

ViewsObject RandomViewsObject(int features, double side_m, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-side_m / 2, side_m / 2);
  ViewsObject o;
  const double min_gap = side_m / 10;
  for (int attempts = 0; static_cast<int>(o.points.size()) < features && attempts < 100000;
       ++attempts) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const bool clear = std::all_of(o.points.begin(), o.points.end(), [&](const Eigen::Vector3d& q) {
      return (p - q).norm() >= min_gap;
    });
    if (clear) o.points.push_back(p);
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : o.points) mean += p;
  mean /= static_cast<double>(o.points.size());
  for (Eigen::Vector3d& p : o.points) p -= mean;
  for (const Eigen::Vector3d& a : o.points)
    for (const Eigen::Vector3d& b : o.points) o.size = std::max(o.size, (a - b).norm());
  return o;
}

vision::PinholeCamera ViewsCamera(const ViewsSceneOptions& o) {
  return vision::PinholeCamera::Create(o.focal_px, o.focal_px, (o.width - 1) / 2.0,
                                       (o.height - 1) / 2.0, {}, o.width, o.height)
      .value();
}

std::vector<ViewsScene> RenderViews(const ViewsObject* object, int count,
                                    const ViewsSceneOptions& o, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0, 1);
  std::normal_distribution<double> noise(0, o.pixel_noise_px);
  const vision::PinholeCamera camera = ViewsCamera(o);
  std::vector<ViewsScene> out;
  for (int v = 0; v < count; ++v) {
    ViewsScene scene;
    const Eigen::Vector3d d = RandomDirection(rng);
    const double roll = 2 * std::numbers::pi * unit(rng);
    const double distance = o.distance_m * (1 + o.distance_jitter * (2 * unit(rng) - 1));
    const Eigen::Vector2d offset((2 * unit(rng) - 1) * o.off_centre_px / o.focal_px,
                                 (2 * unit(rng) - 1) * o.off_centre_px / o.focal_px);
    scene.camera_from_object = Camera(d, roll, distance, offset);
    int background = o.absent_background_points;
    if (object != nullptr) {
      for (const Eigen::Vector3d& p : object->points) {
        const Eigen::Vector2d uv = camera.Project(scene.camera_from_object * p);
        scene.feature_points.push_back(uv + Eigen::Vector2d(noise(rng), noise(rng)));
      }
      const double n = static_cast<double>(object->points.size());
      background =
          static_cast<int>(std::lround(n * o.background_fraction / (1 - o.background_fraction)));
    }
    for (int b = 0; b < background; ++b) {
      scene.background_points.emplace_back(unit(rng) * (o.width - 1), unit(rng) * (o.height - 1));
    }
    for (const Eigen::Vector2d& p : scene.feature_points) {
      if (p.x() >= 0 && p.y() >= 0 && p.x() <= o.width - 1 && p.y() <= o.height - 1) {
        scene.points.push_back(p);
      }
    }
    scene.points.insert(scene.points.end(), scene.background_points.begin(),
                        scene.background_points.end());
    std::shuffle(scene.points.begin(), scene.points.end(), rng);
    if (o.render) {
      cv::Mat image = Backdrop(o, rng);
      for (const Eigen::Vector2d& p : scene.points) {
        DrawMark(image, p, std::numbers::pi * unit(rng), o.mark_contrast);
      }
      cv::Mat sensor(image.size(), CV_32F);
      cv::RNG(rng()).fill(sensor, cv::RNG::NORMAL, 0, o.image_noise);
      image += sensor;
      image.convertTo(scene.image, CV_8U);
    }
    out.push_back(std::move(scene));
  }
  return out;
}

}  // namespace bench
