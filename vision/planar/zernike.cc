#include "vision/planar/zernike.h"

#include <algorithm>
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
    std::vector<std::complex<double>> v;
    v.reserve(polar.size());
    for (const Polar& p : polar) v.push_back(std::polar(Radial(nm.n, nm.m, p.rho), nm.m * p.theta));
    // On a pixel grid the basis functions (n > 0) no longer sum to zero over the disk: the pixelised
    // disk is not round and has the grid's 4-fold symmetry, so a constant leaks into R_n0 and into
    // m = 4, 8 (up to 3 % of Z00 at order 8). Removing the sampled mean restores exact orthogonality
    // to a constant: an intensity offset then changes Z00 alone, as in the continuous case.
    if (nm.n > 0) {
      std::complex<double> mean = 0;
      for (const auto& x : v) mean += x;
      mean /= static_cast<double>(v.size());
      for (auto& x : v) x -= mean;
    }
    for (const auto& x : v) conj_basis_.emplace_back(std::conj(x * norm));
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

void MagnitudeDescriptor(std::span<const std::complex<float>> z, const ZernikeBasis& basis,
                         std::vector<float>* out) {
  const float z00 = std::max(std::abs(z[0]), 1e-3f);  // a black disk has no usable gain
  out->clear();
  for (int k = 1; k < basis.size(); ++k) out->push_back(std::abs(z[k]) / z00);
}

void PhaseDescriptor(std::span<const std::complex<float>> z, const ZernikeBasis& basis,
                     std::vector<float>* out) {
  const std::vector<ZernikeIndex>& index = basis.index();
  const float phi = std::arg(z[1]);  // index 1 is (n, m) = (1, 1)
  out->clear();
  for (int k = 1; k < basis.size(); ++k) {
    const std::complex<float> c = z[k] * std::polar(1.0f, -index[k].m * phi);
    out->push_back(c.real());
    // m = 0 moments are real; Z_11 is real by construction after the rotation.
    if (index[k].m != 0 && k != 1) out->push_back(c.imag());
  }
  float norm = 0;
  for (float v : *out) norm += v * v;
  norm = std::sqrt(norm);
  if (norm > 1e-12f)
    for (float& v : *out) v /= norm;
}

}  // namespace vision
