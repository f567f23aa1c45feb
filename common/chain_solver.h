#pragma once
// The stage matrix of the 2-stage Gauss method on a chain of masses (MODEL.md §4):
// S = M + μ D + μ² K with μ = hλ, complex symmetric tridiagonal. KLU factorizes it once,
// eliminating from both ends of the chain towards the middle (a twisted factor, no
// fill-in); the factor is copied to plain arrays, so Solve calls no library, allocates
// nothing and may run on any thread.
#include <complex>
#include <vector>

namespace hhadp {

class ChainSolver {
 public:
  ChainSolver() = default;  // no chain: size() 0
  // One mass per vehicle, one damping and stiffness per coupler (one fewer). Checks
  // that KLU kept the diagonal and that the copied factor solves S x = b.
  ChainSolver(std::complex<double> mu, const std::vector<double>& mass_kg,
              const std::vector<double>& damping_Ns_per_m,
              const std::vector<double>& stiffness_N_per_m);

  int size() const { return static_cast<int>(dinv_re_.size()); }
  // S x = b in place on size() entries, real and imaginary parts apart.
  void Solve(double* xr, double* xi) const;

 private:
  // Per vehicle j: forward multipliers L_{j,j−1} (rows ≤ twist) and L_{j,j+1} (rows ≥
  // twist) of the unit lower factor, backward multipliers U_{j,j±1}/U_jj towards the
  // twist row, 1/pivot (row scaling folded in).
  int twist_ = 0;  // row where the two eliminations meet
  std::vector<double> top_re_, top_im_, bottom_re_, bottom_im_, back_re_, back_im_, dinv_re_,
      dinv_im_;
};

}  // namespace hhadp
