// Zernike moments of a sampled disk. Z_nm = (n+1)/pi * sum f(x,y) conj(V_nm(x,y)) dA over the unit disk,
// V_nm = R_nm(rho) exp(i m theta), for 0 <= m <= n, n - m even. Rotating the pattern by alpha multiplies
// Z_nm by exp(-i m alpha): magnitudes are rotation invariant, and phases are after subtracting m times a
// reference angle.
#ifndef RECOGNITION_VISION_PLANAR_ZERNIKE_H_
#define RECOGNITION_VISION_PLANAR_ZERNIKE_H_

#include <complex>
#include <span>
#include <vector>

namespace vision {

// Index of (n, m) pairs in the order moments are stored: n ascending, then m ascending.
struct ZernikeIndex {
  int n = 0;
  int m = 0;
};

// Number of (n, m) moments up to `max_order`: for each n, the m in n%2, n%2 + 2, ..., n.
constexpr int ZernikeMomentCount(int max_order) {
  int count = 0;
  for (int n = 0; n <= max_order; ++n) count += n / 2 + 1;
  return count;
}

// Lengths of the two descriptors below at `max_order`: magnitudes leave out Z00; phase-normalised
// moments keep both parts of each complex moment except for the real m = 0 ones and Z11.
constexpr int MagnitudeDescriptorSize(int max_order) { return ZernikeMomentCount(max_order) - 1; }
constexpr int PhaseDescriptorSize(int max_order) {
  const int m_zero = max_order / 2;  // n = 2, 4, ..., max_order
  return 2 * MagnitudeDescriptorSize(max_order) - m_zero - 1;
}

// The basis of one disk sampling, precomputed once and shared (read-only) between threads.
class ZernikeBasis {
 public:
  // `max_order` >= 0; `diameter` >= 2 samples across the disk. Pixel (r, c) of a diameter x diameter
  // patch maps to the unit disk point ((c + 0.5) / (diameter / 2) - 1, (r + 0.5) / (diameter / 2) - 1);
  // pixels whose centre lies outside the disk are ignored.
  ZernikeBasis(int max_order, int diameter);

  int max_order() const { return max_order_; }
  int diameter() const { return diameter_; }
  // Number of (n, m) moments: index().size().
  int size() const { return static_cast<int>(index_.size()); }
  const std::vector<ZernikeIndex>& index() const { return index_; }

  // Moments of a row-major diameter x diameter patch. `out` has size() elements.
  void Compute(std::span<const float> patch, std::span<std::complex<float>> out) const;

 private:
  int max_order_;
  int diameter_;
  std::vector<ZernikeIndex> index_;
  std::vector<int> disk_pixels_;                 // patch offsets inside the disk
  std::vector<std::complex<float>> conj_basis_;  // size() x disk_pixels_.size(), scaled by (n+1)/pi dA
};

// The paper's descriptor: |Z_nm| / |Z_00| for n >= 1 (Kim and Kweon eq. 5). Magnitudes cancel a
// rotation, dividing by Z_00 (the mean intensity) cancels a gain. `z` is in ZernikeBasis order.
void MagnitudeDescriptor(std::span<const std::complex<float>> z, const ZernikeBasis& basis,
                         std::vector<float>* out);

// Ours: Z_nm exp(-i m phi11) for n >= 1, phi11 the phase of Z_11, scaled to unit length. Rotating the
// pattern by a multiplies Z_nm by exp(-i m a) and turns phi11 by -a, so the product is rotation
// invariant yet keeps the relative phases that magnitudes discard. Leaving out Z_00 cancels an
// intensity offset (every other basis function integrates to zero over the disk); unit length cancels
// a gain. Needs max_order >= 1.
void PhaseDescriptor(std::span<const std::complex<float>> z, const ZernikeBasis& basis,
                     std::vector<float>* out);

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_ZERNIKE_H_
