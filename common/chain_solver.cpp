#include "common/chain_solver.h"

#include <klu.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/error.h"

namespace hhadp {
namespace {

using C = std::complex<double>;

// S = M + μ D + μ² K: its diagonal and its off-diagonal S_{c,c+1} = S_{c+1,c}.
struct Chain {
  std::vector<C> diag, off;
};

Chain Assemble(C mu, const std::vector<double>& mass_kg, const std::vector<double>& damping,
               const std::vector<double>& stiffness) {
  const int n = static_cast<int>(mass_kg.size());
  Chain s;
  s.diag.resize(n);
  s.off.resize(n > 0 ? n - 1 : 0);
  for (int i = 0; i < n; ++i) s.diag[i] = mass_kg[i];
  for (int c = 0; c + 1 < n; ++c) {
    const C sigma = mu * damping[c] + mu * mu * stiffness[c];
    s.diag[c] += sigma;
    s.diag[c + 1] += sigma;
    s.off[c] = -sigma;
  }
  return s;
}

// Elimination order given to KLU: from both ends of the chain towards the middle
// vehicle m (0, n−1, 1, n−2, …, m). Each vehicle eliminated has one neighbour left,
// so the factor has no fill-in and is twisted: L_{j,j−1}, U_{j−1,j} for rows ≤ m,
// L_{j,j+1}, U_{j+1,j} for rows ≥ m, and the solve is two independent recurrences of
// half the length. Re S = M + Re(hλ) D + Re((hλ)²) K is SPD (Re(hλ) = h/4,
// Re((hλ)²) = h²/24 > 0), so no pivot is small and KLU keeps the diagonal (checked).
std::vector<int> TwistedOrder(int n, int m) {
  std::vector<int> order;
  for (int top = 0, bottom = n - 1; top < m || bottom > m;) {
    if (top < m) order.push_back(top++);
    if (bottom > m) order.push_back(bottom--);
  }
  order.push_back(m);
  return order;
}

// KLU's factors as klu_z_extract returns them: (R⁻¹ A)(P, Q) = L U with R = diag(rs)
// (rs in pivot order), P and Q the final row and column orders; compressed columns,
// L unit lower (its diagonal first in each column), U upper (its diagonal last), real
// and imaginary parts apart.
struct KluFactors {
  std::vector<int> lp, li, up, ui, p, q;
  std::vector<double> lx, lz, ux, uz, rs;
  int off_diagonal_pivots = -1;
};

// LU factorization of the complex A (compressed columns, values as (re, im) pairs) by
// KLU with `order` as the row and column order: no BTF (so one block) and no fill-
// reducing ordering of its own; its threshold partial pivoting keeps the given diagonal
// unless that is tiny against its column (reported in off_diagonal_pivots). The
// klu_common is local and everything KLU allocated is freed before returning.
bool KluFactorize(std::vector<int>& ap, std::vector<int>& ai, std::vector<double>& ax,
                  std::vector<int>& order, KluFactors& f) {
  const int n = static_cast<int>(ap.size()) - 1;
  klu_common common;
  klu_defaults(&common);
  common.btf = 0;
  common.ordering = 2;  // the given P and Q
  klu_symbolic* symbolic =
      klu_analyze_given(n, ap.data(), ai.data(), order.data(), order.data(), &common);
  klu_numeric* numeric =
      symbolic ? klu_z_factor(ap.data(), ai.data(), ax.data(), symbolic, &common) : nullptr;
  bool ok = numeric != nullptr && common.status == KLU_OK;
  if (ok) {
    f.off_diagonal_pivots = common.noffdiag;
    f.lp.resize(n + 1);
    f.up.resize(n + 1);
    f.li.resize(numeric->lnz);
    f.lx.resize(numeric->lnz);
    f.lz.resize(numeric->lnz);
    f.ui.resize(numeric->unz);
    f.ux.resize(numeric->unz);
    f.uz.resize(numeric->unz);
    f.p.resize(n);
    f.q.resize(n);
    f.rs.resize(n);
    ok =
        klu_z_extract(numeric, symbolic, f.lp.data(), f.li.data(), f.lx.data(), f.lz.data(),
                      f.up.data(), f.ui.data(), f.ux.data(), f.uz.data(), nullptr, nullptr, nullptr,
                      nullptr, f.p.data(), f.q.data(), f.rs.data(), nullptr, &common) != 0;
  }
  klu_z_free_numeric(&numeric, &common);
  klu_free_symbolic(&symbolic, &common);
  return ok;
}

// KLU's factor of S in `order`, checked to keep the diagonal.
KluFactors FactorizeInOrder(const Chain& s, std::vector<int>& order) {
  const int n = static_cast<int>(s.diag.size());
  std::vector<int> ap, ai;  // S in compressed columns, both triangles
  std::vector<double> ax;   // (re, im) pairs
  auto entry = [&](int row, C value) {
    ai.push_back(row);
    ax.push_back(value.real());
    ax.push_back(value.imag());
  };
  for (int j = 0; j < n; ++j) {
    ap.push_back(static_cast<int>(ai.size()));
    if (j > 0) entry(j - 1, s.off[j - 1]);
    entry(j, s.diag[j]);
    if (j + 1 < n) entry(j + 1, s.off[j]);
  }
  ap.push_back(static_cast<int>(ai.size()));
  KluFactors f;
  HHADP_CHECK(KluFactorize(ap, ai, ax, order, f), "KLU could not factorize M + hλ D + (hλ)² K");
  HHADP_CHECK(f.off_diagonal_pivots == 0 && f.p == order && f.q == order,
              "KLU pivoted off the diagonal of M + hλ D + (hλ)² K");
  return f;
}

// The twisted factor in vehicle indices: row scaling rs, the multipliers and U's diagonal.
struct Twisted {
  std::vector<double> rs;
  std::vector<C> lower_top, lower_bottom, back, u_diag;
};

// Copies KLU's factor to vehicle indices. With R = diag(rs), S = (R L R⁻¹)(R U): the
// forward sweep uses the unit lower R L R⁻¹ (entries rs_i L_ij / rs_j), the backward
// sweep U_ij / U_ii and 1 / (rs_i U_ii), so the scaling costs the solve nothing.
Twisted ToVehicleIndices(const KluFactors& f, const std::vector<int>& order, int m) {
  const int n = static_cast<int>(order.size());
  Twisted t;
  t.rs.resize(n);
  for (int k = 0; k < n; ++k) t.rs[order[k]] = f.rs[k];
  t.lower_top.resize(n);
  t.lower_bottom.resize(n);
  t.back.resize(n);
  t.u_diag.resize(n);
  bool twisted = f.lp[n] == 2 * n - 1 && f.up[n] == 2 * n - 1;
  for (int k = 0; twisted && k < n; ++k) {
    const int last = f.up[k + 1] - 1;
    twisted = last >= f.up[k] && f.ui[last] == k;
    if (twisted) t.u_diag[order[k]] = C(f.ux[last], f.uz[last]);
  }
  for (int k = 0; twisted && k < n; ++k) {
    const int col = order[k];
    for (int p = f.lp[k]; twisted && p < f.lp[k + 1]; ++p) {
      const int row = order[f.li[p]];
      const C l = C(f.lx[p], f.lz[p]) * (t.rs[row] / t.rs[col]);
      if (p == f.lp[k])
        twisted = row == col && f.lx[p] == 1.0 && f.lz[p] == 0.0;
      else if (col < m && row == col + 1)
        t.lower_top[row] = l;  // y_j −= l y_{j−1}, j ≤ m
      else if (col > m && row == col - 1)
        t.lower_bottom[row] = l;  // y_j −= l y_{j+1}, j ≥ m
      else
        twisted = false;
    }
    for (int p = f.up[k]; twisted && p + 1 < f.up[k + 1]; ++p) {
      const int row = order[f.ui[p]];
      if ((col <= m && row == col - 1) || (col >= m && row == col + 1))
        t.back[row] = C(f.ux[p], f.uz[p]) / t.u_diag[row];  // x_j −= u x_{j±1} towards m
      else
        twisted = false;
    }
  }
  HHADP_CHECK(twisted, "KLU factor of the chain is not the twisted bidiagonal one");
  return t;
}

// Residual of S x = b for a fixed complex right-hand side, as a normwise backward
// error max|S x − b| / (‖S‖∞ max|x| + max|b|) (scale-free, and fair to the less well
// conditioned S of stiffened couplers).
double BackwardError(const ChainSolver& solver, const Chain& s) {
  const int n = solver.size();
  const auto& diag = s.diag;
  const auto& off = s.off;
  std::vector<double> br(n), bi(n), xr(n), xi(n);
  for (int i = 0; i < n; ++i) {
    br[i] = xr[i] = 1e6 * std::sin(0.7 * i + 0.3);
    bi[i] = xi[i] = 1e6 * std::cos(0.4 * i + 0.1);
  }
  solver.Solve(xr.data(), xi.data());
  double worst = 0.0, s_norm = 0.0, x_max = 0.0, b_max = 0.0;
  for (int i = 0; i < n; ++i) {
    C r = diag[i] * C(xr[i], xi[i]) - C(br[i], bi[i]);
    double row = std::abs(diag[i]);
    if (i > 0) {
      r += off[i - 1] * C(xr[i - 1], xi[i - 1]);
      row += std::abs(off[i - 1]);
    }
    if (i + 1 < n) {
      r += off[i] * C(xr[i + 1], xi[i + 1]);
      row += std::abs(off[i]);
    }
    worst = std::max(worst, std::abs(r));
    s_norm = std::max(s_norm, row);
    x_max = std::max(x_max, std::abs(C(xr[i], xi[i])));
    b_max = std::max(b_max, std::abs(C(br[i], bi[i])));
  }
  return worst / (s_norm * x_max + b_max);
}

}  // namespace

ChainSolver::ChainSolver(std::complex<double> mu, const std::vector<double>& mass_kg,
                         const std::vector<double>& damping_Ns_per_m,
                         const std::vector<double>& stiffness_N_per_m) {
  const Chain s = Assemble(mu, mass_kg, damping_Ns_per_m, stiffness_N_per_m);
  const int n = static_cast<int>(mass_kg.size());
  const int m = (n - 1) / 2;
  twist_ = m;
  std::vector<int> order = TwistedOrder(n, m);
  const Twisted t = ToVehicleIndices(FactorizeInOrder(s, order), order, m);
  for (auto* v :
       {&top_re_, &top_im_, &bottom_re_, &bottom_im_, &back_re_, &back_im_, &dinv_re_, &dinv_im_})
    v->assign(n, 0.0);
  for (int j = 0; j < n; ++j) {
    HHADP_CHECK(std::abs(t.u_diag[j]) > 0.0, "Gauss–Legendre factor: zero pivot");
    const C dinv = 1.0 / (t.rs[j] * t.u_diag[j]);
    top_re_[j] = t.lower_top[j].real();
    top_im_[j] = t.lower_top[j].imag();
    bottom_re_[j] = t.lower_bottom[j].real();
    bottom_im_[j] = t.lower_bottom[j].imag();
    back_re_[j] = t.back[j].real();
    back_im_[j] = t.back[j].imag();
    dinv_re_[j] = dinv.real();
    dinv_im_[j] = dinv.imag();
  }
  const double backward_error = BackwardError(*this, s);
  HHADP_CHECK(backward_error < 1e-12,
              fmt::format("Gauss–Legendre factor: backward error {} of S x = b", backward_error));
}

// S x = b in place with the copied twisted factor, complex arithmetic written out (no
// library complex multiply): the top recurrence y_j = b_j − L_{j,j−1} y_{j−1} and the
// bottom one y_j = b_j − L_{j,j+1} y_{j+1} run interleaved down to the twist row m,
// whose x_m = y_m / d_m starts x_j = y_j / d_j − (U_{j,j+1}/U_jj) x_{j+1} (top) and
// x_j = y_j / d_j − (U_{j,j−1}/U_jj) x_{j−1} (bottom), again interleaved (d = rs U_jj).
void ChainSolver::Solve(double* xr, double* xi) const {
  const int n = size();
  const int m = twist_;
  const double* lr = top_re_.data();
  const double* li = top_im_.data();
  const double* ur = bottom_re_.data();
  const double* ui = bottom_im_.data();
  const double* gr = back_re_.data();
  const double* gi = back_im_.data();
  const double* dr = dinv_re_.data();
  const double* di = dinv_im_.data();
  // Forward: top rows 1 .. m−1, bottom rows n−2 .. m+1.
  const int top = m - 1, bottom = n - 2 - m;
  double tr = xr[0], ti = xi[0], br = xr[n - 1], bi = xi[n - 1];
  int k = 0;
  for (; k < top && k < bottom; ++k) {
    const int jt = 1 + k, jb = n - 2 - k;
    const double ntr = xr[jt] - (lr[jt] * tr - li[jt] * ti);
    const double nti = xi[jt] - (lr[jt] * ti + li[jt] * tr);
    const double nbr = xr[jb] - (ur[jb] * br - ui[jb] * bi);
    const double nbi = xi[jb] - (ur[jb] * bi + ui[jb] * br);
    xr[jt] = tr = ntr;
    xi[jt] = ti = nti;
    xr[jb] = br = nbr;
    xi[jb] = bi = nbi;
  }
  for (int kt = k; kt < top; ++kt) {
    const int jt = 1 + kt;
    const double ntr = xr[jt] - (lr[jt] * tr - li[jt] * ti);
    const double nti = xi[jt] - (lr[jt] * ti + li[jt] * tr);
    xr[jt] = tr = ntr;
    xi[jt] = ti = nti;
  }
  for (int kb = k; kb < bottom; ++kb) {
    const int jb = n - 2 - kb;
    const double nbr = xr[jb] - (ur[jb] * br - ui[jb] * bi);
    const double nbi = xi[jb] - (ur[jb] * bi + ui[jb] * br);
    xr[jb] = br = nbr;
    xi[jb] = bi = nbi;
  }
  // Twist row.
  double yr = xr[m], yi = xi[m];
  if (m > 0) {
    yr -= lr[m] * xr[m - 1] - li[m] * xi[m - 1];
    yi -= lr[m] * xi[m - 1] + li[m] * xr[m - 1];
  }
  if (m + 1 < n) {
    yr -= ur[m] * xr[m + 1] - ui[m] * xi[m + 1];
    yi -= ur[m] * xi[m + 1] + ui[m] * xr[m + 1];
  }
  const double xmr = yr * dr[m] - yi * di[m], xmi = yr * di[m] + yi * dr[m];
  xr[m] = xmr;
  xi[m] = xmi;
  // Backward: top rows m−1 .. 0, bottom rows m+1 .. n−1.
  tr = br = xmr;
  ti = bi = xmi;
  const int up = m, down = n - 1 - m;
  k = 0;
  auto top_row = [&](int j) {
    const double zr = xr[j] * dr[j] - xi[j] * di[j], zi = xr[j] * di[j] + xi[j] * dr[j];
    const double ntr = zr - (gr[j] * tr - gi[j] * ti);
    const double nti = zi - (gr[j] * ti + gi[j] * tr);
    xr[j] = tr = ntr;
    xi[j] = ti = nti;
  };
  auto bottom_row = [&](int j) {
    const double zr = xr[j] * dr[j] - xi[j] * di[j], zi = xr[j] * di[j] + xi[j] * dr[j];
    const double nbr = zr - (gr[j] * br - gi[j] * bi);
    const double nbi = zi - (gr[j] * bi + gi[j] * br);
    xr[j] = br = nbr;
    xi[j] = bi = nbi;
  };
  for (; k < up && k < down; ++k) {
    top_row(m - 1 - k);
    bottom_row(m + 1 + k);
  }
  for (int kt = k; kt < up; ++kt) top_row(m - 1 - kt);
  for (int kb = k; kb < down; ++kb) bottom_row(m + 1 + kb);
}

}  // namespace hhadp
