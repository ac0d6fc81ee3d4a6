#include "vision/zernike.h"

#include <cassert>
#include <cmath>
#include <numbers>

namespace vision {
namespace {

double Factorial(int k) {
  double f = 1;
  for (int i = 2; i <= k; ++i) f *= i;
  return f;
}

// R_nm(rho) = sum_s (-1)^s (n-s)! / (s! ((n+m)/2-s)! ((n-m)/2-s)!) rho^(n-2s)
double Radial(int n, int m, double rho) {
  double r = 0;
  for (int s = 0; s <= (n - m) / 2; ++s) {
    const double c = Factorial(n - s) /
                     (Factorial(s) * Factorial((n + m) / 2 - s) * Factorial((n - m) / 2 - s));
    r += ((s % 2) ? -c : c) * std::pow(rho, n - 2 * s);
  }
  return r;
}

}  // namespace

ZernikeBasis::ZernikeBasis(int max_order, int diameter) : max_order_(max_order), diameter_(diameter) {
  assert(max_order >= 0 && diameter >= 2);
  for (int n = 0; n <= max_order; ++n) {
    for (int m = n % 2; m <= n; m += 2) index_.push_back({n, m});
  }
  const double half = diameter / 2.0;
  struct Polar {
    double rho, theta;
  };
  std::vector<Polar> polar;
  for (int r = 0; r < diameter; ++r) {
    for (int c = 0; c < diameter; ++c) {
      const double x = (c + 0.5) / half - 1;
      const double y = (r + 0.5) / half - 1;
      const double rho = std::hypot(x, y);
      if (rho > 1) continue;
      disk_pixels_.push_back(r * diameter + c);
      polar.push_back({rho, std::atan2(y, x)});
    }
  }
  const double area = 1.0 / (half * half);  // dA of one sample in unit-disk coordinates
  conj_basis_.reserve(index_.size() * polar.size());
  for (const ZernikeIndex& nm : index_) {
    const double norm = (nm.n + 1) / std::numbers::pi * area;
    for (const Polar& p : polar) {
      const double radial = Radial(nm.n, nm.m, p.rho) * norm;
      conj_basis_.emplace_back(static_cast<float>(radial * std::cos(nm.m * p.theta)),
                               static_cast<float>(-radial * std::sin(nm.m * p.theta)));
    }
  }
}

void ZernikeBasis::Compute(std::span<const float> patch, std::span<std::complex<float>> out) const {
  assert(patch.size() == static_cast<size_t>(diameter_ * diameter_));
  assert(out.size() == index_.size());
  const size_t pixels = disk_pixels_.size();
  std::vector<float> samples(pixels);
  for (size_t i = 0; i < pixels; ++i) samples[i] = patch[disk_pixels_[i]];
  const std::complex<float>* basis = conj_basis_.data();
  for (size_t k = 0; k < index_.size(); ++k, basis += pixels) {
    float re = 0, im = 0;
    for (size_t i = 0; i < pixels; ++i) {
      re += samples[i] * basis[i].real();
      im += samples[i] * basis[i].imag();
    }
    out[k] = {re, im};
  }
}

}  // namespace vision
