#include "vision/planar/zernike.h"

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace vision {
namespace {

constexpr int kDiameter = 64;

int IndexOf(const ZernikeBasis& basis, int n, int m) {
  for (int k = 0; k < basis.size(); ++k)
    if (basis.index()[k].n == n && basis.index()[k].m == m) return k;
  return -1;
}

// Samples f(rho, theta) on the patch grid the basis uses.
template <typename F>
std::vector<float> Sample(F f) {
  std::vector<float> patch(kDiameter * kDiameter);
  const double half = kDiameter / 2.0;
  for (int r = 0; r < kDiameter; ++r) {
    for (int c = 0; c < kDiameter; ++c) {
      const double x = (c + 0.5) / half - 1, y = (r + 0.5) / half - 1;
      patch[r * kDiameter + c] = static_cast<float>(f(std::hypot(x, y), std::atan2(y, x)));
    }
  }
  return patch;
}

std::vector<std::complex<float>> Moments(const ZernikeBasis& basis, const std::vector<float>& patch) {
  std::vector<std::complex<float>> z(basis.size());
  basis.Compute(patch, z);
  return z;
}

// A smooth pattern with every angular frequency up to 5 and arbitrary phases, rotated by `alpha`.
double Pattern(double rho, double theta, double alpha) {
  const double t = theta - alpha;
  return 0.5 + 0.2 * rho * std::cos(t + 0.3) + 0.15 * rho * rho * std::cos(2 * t - 1.1) +
         0.1 * std::pow(rho, 3) * std::cos(3 * t + 2.0) + 0.08 * std::pow(rho, 4) * std::sin(4 * t) +
         0.05 * std::pow(rho, 5) * std::cos(5 * t + 0.7) + 0.1 * (1 - rho * rho);
}

TEST(ZernikeBasis, IndexListsEveryOrderAndRepetition) {
  const ZernikeBasis basis(4, 16);
  // n=0: m 0; n=1: 1; n=2: 0,2; n=3: 1,3; n=4: 0,2,4.
  ASSERT_EQ(basis.size(), 9);
  EXPECT_EQ(basis.index()[1].n, 1);
  EXPECT_EQ(basis.index()[1].m, 1);
  EXPECT_EQ(basis.index()[8].n, 4);
  EXPECT_EQ(basis.index()[8].m, 4);
}

TEST(ZernikeDescriptors, SizesMatchWhatTheDescriptorsProduce) {
  for (int order : {1, 2, 5, 8}) {
    const ZernikeBasis basis(order, 16);
    EXPECT_EQ(basis.size(), ZernikeMomentCount(order));
    std::vector<std::complex<float>> z(basis.size(), {0.3f, 0.4f});
    std::vector<float> magnitude, phase;
    MagnitudeDescriptor(z, basis, &magnitude);
    PhaseDescriptor(z, basis, &phase);
    EXPECT_EQ(static_cast<int>(magnitude.size()), MagnitudeDescriptorSize(order)) << order;
    EXPECT_EQ(static_cast<int>(phase.size()), PhaseDescriptorSize(order)) << order;
  }
}

TEST(ZernikeBasis, ConstantPatchHasOnlyZ00) {
  const ZernikeBasis basis(8, kDiameter);
  const auto z = Moments(basis, Sample([](double, double) { return 1.0; }));
  EXPECT_NEAR(z[0].real(), 1.0, 0.01);  // Z00 is the mean intensity
  // Exactly zero elsewhere: the sampled basis is made orthogonal to a constant (see zernike.cc).
  for (int k = 1; k < basis.size(); ++k) EXPECT_NEAR(std::abs(z[k]), 0.0, 1e-5) << "k=" << k;
}

TEST(ZernikeBasis, BasisFunctionProjectsOntoItself) {
  // f = R_nm(rho) cos(m theta) gives Z_nm = 1/2 for m > 0 (orthogonality: int R_nm^2 rho = 1/(2n+2)),
  // and nothing on other moments.
  const ZernikeBasis basis(8, kDiameter);
  // R_42(rho) = 4 rho^4 - 3 rho^2.
  const auto z = Moments(basis, Sample([](double rho, double theta) {
    return (4 * std::pow(rho, 4) - 3 * rho * rho) * std::cos(2 * theta);
  }));
  const int k42 = IndexOf(basis, 4, 2);
  EXPECT_NEAR(z[k42].real(), 0.5, 0.02);
  EXPECT_NEAR(z[k42].imag(), 0.0, 0.02);
  for (int k = 0; k < basis.size(); ++k) {
    if (k != k42) {
      EXPECT_NEAR(std::abs(z[k]), 0.0, 0.03) << "k=" << k;
    }
  }
}

TEST(ZernikeBasis, RotationMultipliesByPhase) {
  const ZernikeBasis basis(8, kDiameter);
  const double alpha = 0.9;
  const auto z = Moments(basis, Sample([](double r, double t) { return Pattern(r, t, 0); }));
  const auto zr = Moments(basis, Sample([&](double r, double t) { return Pattern(r, t, alpha); }));
  for (int k = 0; k < basis.size(); ++k) {
    const std::complex<float> expected =
        z[k] * std::polar(1.0f, static_cast<float>(-basis.index()[k].m * alpha));
    EXPECT_NEAR(std::abs(zr[k] - expected), 0.0, 0.015) << "k=" << k;
  }
}

TEST(ZernikeDescriptors, MagnitudeIsRotationAndGainInvariant) {
  const ZernikeBasis basis(8, kDiameter);
  std::vector<float> d, dr;
  MagnitudeDescriptor(Moments(basis, Sample([](double r, double t) { return Pattern(r, t, 0); })),
                      basis, &d);
  MagnitudeDescriptor(
      Moments(basis, Sample([](double r, double t) { return 1.7 * Pattern(r, t, 2.4); })), basis, &dr);
  ASSERT_EQ(d.size(), dr.size());
  for (size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], dr[i], 0.01) << i;
}

TEST(ZernikeDescriptors, PhaseIsRotationGainAndOffsetInvariant) {
  const ZernikeBasis basis(8, kDiameter);
  std::vector<float> d, dr;
  PhaseDescriptor(Moments(basis, Sample([](double r, double t) { return Pattern(r, t, 0); })), basis,
                  &d);
  PhaseDescriptor(
      Moments(basis, Sample([](double r, double t) { return 0.6 * Pattern(r, t, -1.3) + 0.2; })),
      basis, &dr);
  ASSERT_EQ(d.size(), dr.size());
  float distance = 0;
  for (size_t i = 0; i < d.size(); ++i) distance += (d[i] - dr[i]) * (d[i] - dr[i]);
  // What is left is the pixel grid's rotation error; unit vectors of unrelated patterns sit near 1.4.
  EXPECT_LT(std::sqrt(distance), 0.05);
}

TEST(ZernikeDescriptors, PhaseSeparatesWhatMagnitudesConfuse) {
  // Mirroring keeps every magnitude but not the relative phases.
  const ZernikeBasis basis(8, kDiameter);
  std::vector<float> m, mm, p, pm;
  const auto z = Moments(basis, Sample([](double r, double t) { return Pattern(r, t, 0); }));
  const auto zm = Moments(basis, Sample([](double r, double t) { return Pattern(r, -t, 0); }));
  MagnitudeDescriptor(z, basis, &m);
  MagnitudeDescriptor(zm, basis, &mm);
  PhaseDescriptor(z, basis, &p);
  PhaseDescriptor(zm, basis, &pm);
  float dm = 0, dp = 0;
  for (size_t i = 0; i < m.size(); ++i) dm += (m[i] - mm[i]) * (m[i] - mm[i]);
  for (size_t i = 0; i < p.size(); ++i) dp += (p[i] - pm[i]) * (p[i] - pm[i]);
  EXPECT_LT(std::sqrt(dm), 0.02);
  EXPECT_GT(std::sqrt(dp), 0.1);
}

}  // namespace
}  // namespace vision
