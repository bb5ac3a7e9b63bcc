/* ----------------------------------------------------------------------
   ftmodes: geometry of the constant-suction toroidal capillary bridge, and its table.

   Pure C++ (no LIGGGHTS types): included by cohesion_model_capillary_toroidal.h and by the standalone
   accuracy check tests/capillary_table_check.cpp. The table (class Table) also holds the capillary/exact
   model's node values (Table::load, capillary_exact_table.h). See envs/liggghts/README.md.

   Meridian = circular arc of radius r_ext whose centre is r_int + r_ext from the axis;
   filling half-angles phi1, phi2 at the sphere centres; contact angle theta; gap D:
     (a) R1 sin(phi1) + r_ext sin(phi1+theta) = r_int + r_ext
     (b) R2 sin(phi2) + r_ext sin(phi2+theta) = r_int + r_ext
     (c) R1 (1-cos phi1) + R2 (1-cos phi2) + D = r_ext [cos(phi1+theta) + cos(phi2+theta)]
     (d) S = T (1/r_ext - 1/r_int)                                  (Young-Laplace)
   Gorge force F = S pi r_int^2 + 2 pi T r_int (attractive, along the line of centres).
   For a given phi1, (a)+(d) give r_ext (a quadratic), (a)=(b) gives phi2 and (c) gives D(phi1).
   D(phi1) rises from 0 to D_rup (the fold) and falls through 0 at phi1 = phi_0: the stable
   bridge is the root on [phi_fold, phi_0], where D decreases monotonically.
   Sphere "1" is always the larger sphere of the pair (better conditioned).

   Table (class Table): at constant S, T, theta a bridge depends on R1, R2 and the gap only. Its
   variable is v = sqrt(1 - (r^2 - R^2) / (r_rup^2 - R^2)) in [0, 1], r = centre distance, R = R1 + R2,
   r_rup = R + D_rup (v = 1 at contact, v = 0 at rupture; v ~ sqrt(1 - D/D_rup) near the fold, where F and
   V have a square-root singularity in D but are analytic in v). It takes one square root per step and
   none of r itself. The caller needs G = F / r (the force per unit centre distance: the force vector is
   -G (x_i - x_j), with no square root of r^2 and no division). H = F (R1 + R2) / r (smooth in the radii
   like F; G = H / (R1 + R2) per bridge) and V are tabulated on a grid of R1, R2 (uniform in ln R) x v
   (uniform, nu intervals) from the exact solution, and interpolated by piecewise cubics (4-point
   Lagrange) in all three variables. One bridge has fixed radii, so its R interpolation is done once per
   v interval it visits: Table::collapse() returns the 8 coefficients of the two cubics in v (F and V) on
   one interval, which the caller caches in the contact history; a step inside the cached interval costs
   two cubic evaluations. The cubics are written in s = t - 1 (t in [0, 1] across the interval), so that
   their constant terms are G and V at the interval's upper end: in the last interval, at contact
   (r = R1 + R2 there, so F at contact = G (R1 + R2)).
------------------------------------------------------------------------- */

#ifndef FTMODES_CAPILLARY_TOROIDAL_GEOMETRY_H_
#define FTMODES_CAPILLARY_TOROIDAL_GEOMETRY_H_

#include <cmath>
#include <algorithm>
#include <vector>

namespace FtmodesCapillary {

  // Geometry for one filling angle phi1. Only products of sines and cosines appear: the angles
  // phi1 + theta, phi2 and phi2 + theta enter through angle-addition formulas (one sincos per evaluation);
  // the angle phi2 itself is only needed for the water volume (atan2 in volume()).
  struct Shape {
    double D, dD;           // gap for this phi1 and dD/dphi1
    double r_ext, r_int;
    double sp, cp, st, ct;  // sin/cos of phi1 and of phi1 + theta
    double s2, c2, st2, ct2;// sin/cos of phi2 and of phi2 + theta
    bool ok;
  };

  struct Params {
    double R1, R2;          // R1 >= R2
    double S, T, theta;
    double cth, sth;        // cos(theta), sin(theta)
    bool equal;             // R1 == R2: phi2 = phi1 exactly
  };

  inline void set_angle(Params &p, const double theta)
  {
    p.theta = theta;
    p.cth = cos(theta);
    p.sth = sin(theta);
  }

  inline void set_radii(Params &p, const double Ra, const double Rb)
  {
    p.R1 = std::max(Ra, Rb);
    p.R2 = std::min(Ra, Rb);
    p.equal = (p.R1 == p.R2);
  }

  // Evaluate the geometry for filling angle phi1 on sphere 1 (with the derivative if want_dD).
  inline void eval(const Params &p, const double phi1, Shape &s, const bool want_dD)
  {
    s.ok = false;
    const double sp = sin(phi1), cp = cos(phi1);
    const double st = sp * p.cth + cp * p.sth, ct = cp * p.cth - sp * p.sth;   // phi1 + theta
    const double a = p.R1 * sp;                 // triple-line radius on sphere 1
    const double c = 1.0 - st;
    if (!(a > 0.0)) return;
    const double B = p.S * a + p.T * (1.0 + c);
    // B^2 - 4 S c T a written as a sum of non-negative terms (no cancellation)
    const double Bm = p.S * a + p.T * (1.0 - c);
    const double disc = Bm * Bm + 4.0 * c * p.T * p.T;
    const double sq = sqrt(disc);
    const double r_ext = 2.0 * p.T * a / (B + sq);   // smaller root of S c r^2 - B r + T a = 0, cancellation-free
    const double r_int = a - c * r_ext;
    if (!(r_ext > 0.0) || !(r_int > 0.0)) return;
    const double K = a + r_ext * st;                  // = r_int + r_ext

    double s2, c2, dphi2_dr = 0.0, dphi2_dK = 0.0;
    if (p.equal) {
      s2 = sp; c2 = cp;
    } else {
      // (b): A sin(phi2 + psi) = K with A cos(psi) = R2 + r_ext cos(theta), A sin(psi) = r_ext sin(theta)
      const double Ac = p.R2 + r_ext * p.cth, As = r_ext * p.sth;
      const double A = sqrt(Ac * Ac + As * As);
      const double cpsi = Ac / A, spsi = As / A;
      const double q = K / A;
      if (q > 1.0) return;
      const double sq1 = sqrt(std::max(1.0 - q * q, 0.0));
      // phi2 on the same side of the maximum of R sin(phi) + r_ext sin(phi + theta) as phi1:
      // phi1 + psi1 <= pi/2  <=>  R1 cos(phi1) + r_ext cos(phi1 + theta) >= 0
      const bool branch_up = (p.R1 * cp + r_ext * ct >= 0.0);
      if (branch_up) { s2 = q * cpsi - sq1 * spsi; c2 = sq1 * cpsi + q * spsi; }   // phi2 = asin(q) - psi
      else           { s2 = q * cpsi + sq1 * spsi; c2 = q * spsi - sq1 * cpsi; }   // phi2 = pi - asin(q) - psi
      if (!(s2 > 0.0)) return;
      if (want_dD) {
        const double sq1d = std::max(sq1, 1e-150);
        const double dA_dr = (r_ext + p.R2 * p.cth) / A;
        const double dpsi_dr = p.R2 * p.sth / (A * A);
        const double dq_dr = -K * dA_dr / (A * A);
        const double dq_dK = 1.0 / A;
        const double sgn = branch_up ? 1.0 : -1.0;
        dphi2_dr = sgn * dq_dr / sq1d - dpsi_dr;
        dphi2_dK = sgn * dq_dK / sq1d;
      }
    }
    const double st2 = s2 * p.cth + c2 * p.sth, ct2 = c2 * p.cth - s2 * p.sth;   // phi2 + theta
    s.D = r_ext * (ct + ct2) - p.R1 * (1.0 - cp) - p.R2 * (1.0 - c2);
    s.r_ext = r_ext;
    s.r_int = r_int;
    s.sp = sp; s.cp = cp; s.st = st; s.ct = ct;
    s.s2 = s2; s.c2 = c2; s.st2 = st2; s.ct2 = ct2;
    s.ok = true;
    if (!want_dD) return;

    const double da = p.R1 * cp;
    const double dc = -ct;
    const double dB = p.S * da + p.T * dc;
    const double ddisc = 2.0 * B * dB - 4.0 * p.S * p.T * (dc * a + c * da);
    const double dsq = ddisc / (2.0 * sq);
    const double dr = 2.0 * p.T * (da * (B + sq) - a * (dB + dsq)) / ((B + sq) * (B + sq));
    const double dK = da + dr * st + r_ext * ct;
    const double dphi2 = p.equal ? 1.0 : dphi2_dr * dr + dphi2_dK * dK;
    s.dD = dr * (ct + ct2) - r_ext * (st + st2 * dphi2) - p.R1 * sp - p.R2 * s2 * dphi2;
  }

  inline double force(const Params &p, const double r_int)
  {
    return p.S * M_PI * r_int * r_int + 2.0 * M_PI * p.T * r_int;
  }

  // Water volume: solid of revolution under the meridian arc between the triple lines, minus the two caps.
  // Axial coordinate u from the neck: u1 = -r cos(phi1 + theta), u2 = r cos(phi2 + theta);
  // sqrt(r^2 - u_i^2) = r sin(phi_i + theta), asin(u1/r) + ... = pi - phi1 - phi2 - 2 theta.
  inline double volume(const Params &p, const double phi1, const Shape &s)
  {
    const double r = s.r_ext, rc = s.r_int + s.r_ext;
    const double phi2 = p.equal ? phi1 : atan2(s.s2, s.c2);
    const double u1 = -r * s.ct, u2 = r * s.ct2;
    const double L = u2 - u1;
    const double G21 = 0.5 * (u2 * r * s.st2 - u1 * r * s.st + r * r * (M_PI - phi1 - phi2 - 2.0 * p.theta));
    const double inner = rc * rc * L - 2.0 * rc * G21 + r * r * L - (u2 * u2 * u2 - u1 * u1 * u1) / 3.0;
    const double h1 = p.R1 * (1.0 - s.cp), h2 = p.R2 * (1.0 - s.c2);
    const double caps = M_PI * h1 * h1 * (3.0 * p.R1 - h1) / 3.0 + M_PI * h2 * h2 * (3.0 * p.R2 - h2) / 3.0;
    return M_PI * inner - caps;
  }

  // Bracketed Newton for D(phi) = target on [lo, hi] with D decreasing; starts at x0.
  // accept > 0 (per-step solves, phi_fold = the fold): a Newton step smaller than accept x (distance of x
  // from the fold) is taken without a further evaluation of its residual; its truncation error is
  // ~ step^2 / (2 (x - phi_fold)) <= accept^2/2 (x - phi_fold). In quasi-static motion the stored phi moves
  // by ~1e-6 x per step, so a warm start then costs one evaluation with derivative and one without.
  // accept = 0: iterate to |D - target| <= 1e-15 (R1 + R2) (or a step below 1e-15 x).
  inline bool solve_stable(const Params &p, double lo, double hi, double x0, const double target,
                           const double phi_fold, const double accept, double &phi, Shape &s)
  {
    double x = (x0 > lo && x0 < hi) ? x0 : 0.5 * (lo + hi);
    const double dtol = 1e-15 * (p.R1 + p.R2);
    for (int it = 0; it < 100; ++it) {
      eval(p, x, s, true);
      if (!s.ok) {            // should not happen inside the bracket; shrink towards the fold
        hi = x; x = 0.5 * (lo + hi); continue;
      }
      const double f = s.D - target;
      if (f > 0.0) lo = x; else hi = x;
      if (fabs(f) <= dtol) { phi = x; return true; }
      double xn = (s.dD < 0.0) ? x - f / s.dD : 0.5 * (lo + hi);
      if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
      const double step = fabs(xn - x);
      if (step <= 1e-15 * x || step <= accept * (x - phi_fold)) {
        phi = xn; eval(p, xn, s, false); return s.ok;
      }
      x = xn;
    }
    phi = x;
    eval(p, x, s, false);
    return s.ok;
  }

  struct Bridge0 {
    double phi_fold, phi_0, D_rup, F0, V0;
    bool ok;
  };

  // The fold is the root of dD/dphi1 (a simple root: D is concave there). Bracketed secant (Illinois)
  // on [a, c] with dD(a) > 0 > dD(c); gives phi_fold to ~1e-15 relative, so that the force at the fold is
  // as accurate as elsewhere (a search for the maximum of D would locate it only to ~1e-8).
  inline bool refine_fold(const Params &p, double a, double c, double &phi_fold, double &D_rup)
  {
    Shape s;
    eval(p, a, s, true); if (!s.ok) return false;
    double fa = s.dD;
    const double Da = s.D;
    eval(p, c, s, true); if (!s.ok) return false;
    double fc = s.dD;
    if (!(fa > 0.0) || !(fc < 0.0)) return false;
    int side = 0;
    double x = a, Dx = Da;
    for (int it = 0; it < 200; ++it) {
      x = (a * fc - c * fa) / (fc - fa);
      if (!(x > a && x < c)) x = 0.5 * (a + c);
      eval(p, x, s, true);
      if (!s.ok) return false;
      const double fx = s.dD;
      Dx = s.D;
      if (fx == 0.0) break;
      if (fx > 0.0) { a = x; fa = fx; if (side == 1) fc *= 0.5; side = 1; }
      else          { c = x; fc = fx; if (side == -1) fa *= 0.5; side = -1; }
      if (c - a <= 4e-16 * c) break;
    }
    // the root of dD (not the largest D of the bracket: D is flat here, its differences are round-off)
    phi_fold = x; D_rup = Dx;
    return D_rup > 0.0;
  }

  // The D = 0 root of the stable branch, bracketed by [lo, hi], and the force and volume there.
  inline bool contact_bridge(const Params &p, Bridge0 &b, const double lo, const double hi)
  {
    Shape s;
    double phi0;
    if (!solve_stable(p, lo, hi, 0.5 * (lo + hi), 0.0, b.phi_fold, 0.0, phi0, s)) return false;  // full precision
    b.phi_0 = phi0;
    b.F0 = force(p, s.r_int);
    b.V0 = volume(p, phi0, s);
    return true;
  }

  // Once per bridge (exact mode) or per table node: locate the fold (max of D) and the D = 0 root of the
  // stable branch.
  inline void characterise(const Params &p, Bridge0 &b)
  {
    b.ok = false;
    Shape s;
    const int n = 96;
    const double phi_hi = std::min(0.5 * M_PI + 0.45, M_PI - p.theta) - 1e-9;
    double best = -1e300; int ibest = -1;
    double Ds[n + 1];
    bool oks[n + 1];
    for (int k = 1; k <= n; ++k) {
      const double x = phi_hi * k / n;
      eval(p, x, s, false);
      oks[k] = s.ok; Ds[k] = s.ok ? s.D : -1e300;
      if (s.ok && s.D > best) { best = s.D; ibest = k; }
    }
    if (ibest < 0) return;
    double a = phi_hi * std::max(ibest - 1, 0) / n, c = phi_hi * std::min(ibest + 1, n) / n;
    if (a <= 0.0) a = 1e-9 * phi_hi;
    if (!refine_fold(p, a, c, b.phi_fold, b.D_rup)) {
      // fallback: golden-section search for the maximum of D
      const double g = 0.5 * (sqrt(5.0) - 1.0);
      double x1 = c - g * (c - a), x2 = a + g * (c - a), f1, f2;
      eval(p, x1, s, false); f1 = s.ok ? s.D : -1e300;
      eval(p, x2, s, false); f2 = s.ok ? s.D : -1e300;
      for (int it = 0; it < 200 && (c - a) > 1e-14 * c; ++it) {
        if (f1 > f2) { c = x2; x2 = x1; f2 = f1; x1 = c - g * (c - a); eval(p, x1, s, false); f1 = s.ok ? s.D : -1e300; }
        else         { a = x1; x1 = x2; f1 = f2; x2 = a + g * (c - a); eval(p, x2, s, false); f2 = s.ok ? s.D : -1e300; }
      }
      b.phi_fold = (f1 > f2) ? x1 : x2;
      b.D_rup = std::max(f1, f2);
    }
    if (!(b.D_rup > 0.0)) return;
    // first grid point beyond the fold with D < 0 brackets phi_0
    int k0 = -1;
    for (int k = ibest + 1; k <= n; ++k) {
      if (!oks[k]) break;
      if (Ds[k] < 0.0) { k0 = k; break; }
    }
    if (k0 < 0) return;
    const double lo = std::max(b.phi_fold, phi_hi * (k0 - 1) / n), hi = phi_hi * k0 / n;
    if (!contact_bridge(p, b, lo, hi)) return;
    b.ok = true;
  }

  // The table variable: 1 / (r_rup^2 - R^2) of a bridge (R = R1 + R2), so that v^2 = 1 - (r^2 - R^2) * B.
  inline double inverse_rupture_span(const double radsum, const double D_rup)
  {
    return 1.0 / (D_rup * (2.0 * radsum + D_rup));
  }

  // The gap at which the table variable is v (inverse of v^2 = 1 - (r^2 - R^2) B), cancellation-free.
  inline double gap_at(const double radsum, const double D_rup, const double v)
  {
    const double span = D_rup * (2.0 * radsum + D_rup) * (1.0 - v * v);   // r^2 - R^2
    return span / (sqrt(radsum * radsum + span) + radsum);
  }

  // 4-point Lagrange weights at x for nodes 0, 1, 2, 3.
  inline void lagrange4(const double x, double w[4])
  {
    const double x0 = x, x1 = x - 1.0, x2 = x - 2.0, x3 = x - 3.0;
    w[0] = -x1 * x2 * x3 / 6.0;
    w[1] =  x0 * x2 * x3 / 2.0;
    w[2] = -x0 * x1 * x3 / 2.0;
    w[3] =  x0 * x1 * x2 / 6.0;
  }

  class Table {
  public:
    // Coefficients of one interval: G0 V0 G1 G2 G3 V1 V2 V3, with G(s) = G0 + s (G1 + s (G2 + s G3)),
    // s = t - 1 in [-1, 0] (same for V): G0, V0 are the values at the interval's upper end. (The table
    // itself holds H = G (R1 + R2) of its nodes; collapse() returns G for one bridge.)
    enum { NCOEF = 8, C_G0 = 0, C_V0 = 1, C_G1 = 2, C_V1 = 5 };

    Table() : nr_(0), nu_(0), lr0_(0.0), dlr_(1.0), rlo_(0.0), rhi_(0.0) {}

    int nu() const { return nu_; }
    bool empty() const { return nr_ == 0; }
    double rmin() const { return rlo_; }
    double rmax() const { return rhi_; }
    int nr() const { return nr_; }
    size_t bytes() const { return coef_.size() * sizeof(double); }

    // Build for radii in [rmin, rmax]: nodes uniform in ln R with spacing <= dlr, nu intervals in v.
    // Returns false if a node bridge could not be characterised.
    bool build(const Params &p0, const double rmin, const double rmax, const double dlr, const int nu,
               const int nr_max)
    {
      nr_ = 0;
      nu_ = nu;
      double l0 = log(rmin), l1 = log(rmax);
      int nint = (int)ceil((l1 - l0) / dlr - 1e-9);
      nint = std::max(nint, 3);                       // at least 4 nodes (one cubic stencil)
      if (nint + 1 > nr_max) nint = nr_max - 1;
      const double mid = 0.5 * (l0 + l1);
      if (l1 - l0 < 3.0 * dlr) { l0 = mid - 1.5 * dlr; l1 = mid + 1.5 * dlr; }   // narrow range: 3 x dlr
      const int nr = nint + 1;
      lr0_ = l0;
      dlr_ = (l1 - l0) / nint;
      // usable range: the whole grid (>= [rmin, rmax]); a hair inside so that exp/log round-off stays inside
      rlo_ = exp(l0) * (1.0 + 1e-14);
      rhi_ = exp(l1) * (1.0 - 1e-14);
      if (rlo_ > rmin) rlo_ = rmin;
      if (rhi_ < rmax) rhi_ = rmax;
      allocate(nr);
      std::vector<double> Hn(nu + 1), Vn(nu + 1);
      for (int a = 0; a < nr; ++a) {
        for (int b = 0; b <= a; ++b) {
          Params p = p0;
          set_radii(p, exp(lr0_ + a * dlr_), exp(lr0_ + b * dlr_));
          if (a == b) p.R2 = p.R1, p.equal = true;
          Bridge0 br;
          characterise(p, br);
          if (!br.ok) return false;
          if (!curve(p, br, Hn, Vn)) return false;
          store_node((size_t)a * nr + b, br.D_rup, br.phi_fold, Hn, Vn);
          store_node((size_t)b * nr + a, br.D_rup, br.phi_fold, Hn, Vn);
        }
      }
      nr_ = nr;
      return true;
    }

    // A table of node values computed elsewhere (capillary/exact: by the project's Young-Laplace solver):
    // nr radius nodes at ln R = lr0 + a dlr, nu v intervals; per node pair (a, b), row-major, D_rup and
    // H_j = F (R1 + R2) / r, V_j at v_j = j / nu (j = 0..nu). The range is the grid's own.
    bool load(const double lr0, const double dlr, const int nr, const int nu, const std::vector<double> &drup,
              const std::vector<double> &H, const std::vector<double> &V)
    {
      nr_ = 0;
      const size_t nodes = (size_t)nr * nr;
      if (nr < 4 || nu < 3 || drup.size() != nodes || H.size() != nodes * (nu + 1) || V.size() != H.size())
        return false;
      nu_ = nu;
      lr0_ = lr0;
      dlr_ = dlr;
      // the end nodes themselves are inside (a radius a round-off beyond them extrapolates by ~1e-14)
      rlo_ = exp(lr0) * (1.0 - 1e-14);
      rhi_ = exp(lr0 + (nr - 1) * dlr) * (1.0 + 1e-14);
      allocate(nr);
      std::vector<double> Hn(nu + 1), Vn(nu + 1);
      for (size_t node = 0; node < nodes; ++node) {
        if (!(drup[node] > 0.0)) return false;
        Hn.assign(H.begin() + node * (nu + 1), H.begin() + (node + 1) * (nu + 1));
        Vn.assign(V.begin() + node * (nu + 1), V.begin() + (node + 1) * (nu + 1));
        store_node(node, drup[node], 0.0, Hn, Vn);
      }
      nr_ = nr;
      return true;
    }

    // Largest D_rup / (R1 + R2) over the nodes (the contact distance a run with this table needs).
    double max_rupture_ratio() const
    {
      double ratio = 0.0;
      for (int a = 0; a < nr_; ++a)
        for (int b = 0; b < nr_; ++b)
          ratio = std::max(ratio, drup_[(size_t)a * nr_ + b] / (exp(lr0_ + a * dlr_) + exp(lr0_ + b * dlr_)));
      return ratio;
    }

    // Interpolation weights and stencil of one bridge in the radius directions. False outside the table.
    struct Stencil { int j1, j2; double w1[4], w2[4]; };

    bool stencil(const double R1, const double R2, Stencil &st) const
    {
      if (nr_ == 0 || R1 < rlo_ || R1 > rhi_ || R2 < rlo_ || R2 > rhi_) return false;
      one_axis(R1, st.j1, st.w1);
      one_axis(R2, st.j2, st.w2);
      return true;
    }

    // 2D-interpolated fold angle and rupture distance (starting guesses; formation refines them).
    void fold_guess(const Stencil &st, double &phi_fold, double &drup) const
    {
      phi_fold = 0.0; drup = 0.0;
      for (int p = 0; p < 4; ++p)
        for (int q = 0; q < 4; ++q) {
          const double w = st.w1[p] * st.w2[q];
          const size_t node = (size_t)(st.j1 + p) * nr_ + (st.j2 + q);
          phi_fold += w * fold_[node];
          drup += w * drup_[node];
        }
    }

    // The 8 cubic coefficients (G, V) of v interval i for a bridge with stencil st; radsum = R1 + R2.
    void collapse(const Stencil &st, const int i, const double radsum, double out[NCOEF]) const
    {
      for (int m = 0; m < NCOEF; ++m) out[m] = 0.0;
      for (int p = 0; p < 4; ++p) {
        const size_t row = (size_t)(st.j1 + p) * nr_ + st.j2;
        for (int q = 0; q < 4; ++q) {
          const double w = st.w1[p] * st.w2[q];
          const double *c = &coef_[((row + q) * nu_ + i) * NCOEF];
          for (int m = 0; m < NCOEF; ++m) out[m] += w * c[m];
        }
      }
      const double inv = 1.0 / radsum;           // H -> G
      out[C_G0] *= inv;
      for (int m = 0; m < 3; ++m) out[C_G1 + m] *= inv;
    }

    // Interval index and local coordinate of v in [0, 1].
    inline void locate(const double v, int &i, double &t) const
    {
      const double s = v * nu_;
      i = (int)s;
      if (i >= nu_) i = nu_ - 1;
      if (i < 0) i = 0;
      t = s - i;
    }

    // F and V at s = t - 1 from one interval's coefficients
    static inline double cubic_G(const double *c, const double s)
    {
      return ((c[C_G1 + 2] * s + c[C_G1 + 1]) * s + c[C_G1]) * s + c[C_G0];
    }
    static inline double cubic_V(const double *c, const double s)
    {
      return ((c[C_V1 + 2] * s + c[C_V1 + 1]) * s + c[C_V1]) * s + c[C_V0];
    }

    // G = F / r and V of one bridge at table variable v from the table, without caching.
    bool value(const double R1, const double R2, const double v, double &G, double &V) const
    {
      Stencil st;
      if (!stencil(R1, R2, st)) return false;
      int i; double t;
      locate(v, i, t);
      double c[NCOEF];
      collapse(st, i, R1 + R2, c);
      G = cubic_G(c, t - 1.0);
      V = cubic_V(c, t - 1.0);
      return true;
    }

    // Largest relative deviation of the table from the exact solution at check points where the
    // interpolation error peaks: radii midway between nodes (edge cells, where the stencils are one-sided,
    // and the middle), v midway between nodes near the fold, in the middle and at contact, and v = 0, 1.
    void self_check(const Params &p0, double &errF, double &errV) const
    {
      errF = errV = 0.0;
      if (nr_ == 0) { errF = errV = 1e300; return; }
      const double cells[3] = {0.5, 0.5 * (nr_ - 1), nr_ - 1.5};
      const double vs[10] = {0.0, 0.5 / nu_, 1.5 / nu_, 2.5 / nu_, 0.25 + 0.5 / nu_, 0.5 + 0.5 / nu_,
                             0.75 + 0.5 / nu_, 1.0 - 1.5 / nu_, 1.0 - 0.5 / nu_, 1.0};
      for (int ia = 0; ia < 3; ++ia)
        for (int ib = 0; ib <= ia; ++ib) {
          Params p = p0;
          const double Ra = std::min(std::max(exp(lr0_ + cells[ia] * dlr_), rlo_), rhi_);
          const double Rb = std::min(std::max(exp(lr0_ + cells[ib] * dlr_), rlo_), rhi_);
          set_radii(p, Ra, Rb);
          Bridge0 b;
          characterise(p, b);
          if (!b.ok) { errF = errV = 1e300; return; }
          for (int k = 0; k < 10; ++k) {
            const double v = vs[k];
            Shape s;
            double phi = b.phi_0, F, V, Gt, Vt;
            if (v == 0.0) { phi = b.phi_fold; eval(p, phi, s, false); }
            else if (v == 1.0) eval(p, phi, s, false);
            else if (!solve_stable(p, b.phi_fold, b.phi_0, 0.5 * (b.phi_fold + b.phi_0), gap_at(p.R1 + p.R2, b.D_rup, v),
                                   b.phi_fold, 0.0, phi, s)) { errF = errV = 1e300; return; }
            F = force(p, s.r_int);
            V = volume(p, phi, s);
            if (!value(p.R1, p.R2, v, Gt, Vt)) { errF = errV = 1e300; return; }
            const double r = p.R1 + p.R2 + (v == 0.0 ? b.D_rup : (v == 1.0 ? 0.0 : gap_at(p.R1 + p.R2, b.D_rup, v)));
            errF = std::max(errF, fabs(Gt * r / F - 1.0));
            errV = std::max(errV, fabs(Vt / V - 1.0));
          }
        }
    }

  private:
    void allocate(const int nr)
    {
      coef_.assign((size_t)nr * nr * nu_ * NCOEF, 0.0);
      drup_.assign((size_t)nr * nr, 0.0);
      fold_.assign((size_t)nr * nr, 0.0);
    }

    // the cubics of every v interval of one node pair from its node values
    void store_node(const size_t node, const double drup, const double fold, const std::vector<double> &Hn,
                    const std::vector<double> &Vn)
    {
      drup_[node] = drup;
      fold_[node] = fold;
      for (int i = 0; i < nu_; ++i) {
        double *c = &coef_[(node * nu_ + i) * NCOEF], cf[4], cv[4];
        cubic_coefficients(Hn, i, cf);
        cubic_coefficients(Vn, i, cv);
        c[C_G0] = cf[0]; c[C_V0] = cv[0];
        for (int m = 1; m < 4; ++m) { c[C_G1 + m - 1] = cf[m]; c[C_V1 + m - 1] = cv[m]; }
      }
    }

    void one_axis(const double R, int &j0, double w[4]) const
    {
      const double x = (log(R) - lr0_) / dlr_;
      int k = (int)floor(x);
      j0 = std::min(std::max(k - 1, 0), nr_ - 4);
      lagrange4(x - j0, w);
    }

    // Exact H = F (R1 + R2) / r and V at v_j = j/nu, j = 0..nu (v = 0: the fold; v = 1: contact);
    // r = R1 + R2 + gap.
    static bool curve(const Params &p, const Bridge0 &br, std::vector<double> &Hn, std::vector<double> &Vn)
    {
      const int nu = (int)Hn.size() - 1;
      const double R = p.R1 + p.R2;
      Shape s;
      eval(p, br.phi_fold, s, false);
      if (!s.ok) return false;
      Hn[0] = force(p, s.r_int) * R / (R + br.D_rup);
      Vn[0] = volume(p, br.phi_fold, s);
      Hn[nu] = br.F0;
      Vn[nu] = br.V0;
      double phi = br.phi_fold;
      for (int j = 1; j < nu; ++j) {
        const double gap = gap_at(R, br.D_rup, (double)j / nu);
        double x;
        if (!solve_stable(p, br.phi_fold, br.phi_0, phi, gap, br.phi_fold, 0.0, x, s)) return false;
        phi = x;
        Hn[j] = force(p, s.r_int) * R / (R + gap);
        Vn[j] = volume(p, x, s);
      }
      return true;
    }

    // Monomial coefficients in s = (v - v_{i+1}) nu of the cubic through 4 nodes around interval i.
    void cubic_coefficients(const std::vector<double> &y, const int i, double *c) const
    {
      const int j0 = std::min(std::max(i - 1, 0), nu_ - 3);
      double tau[4];
      for (int k = 0; k < 4; ++k) tau[k] = (double)(j0 + k - (i + 1));
      for (int m = 0; m < 4; ++m) c[m] = 0.0;
      for (int k = 0; k < 4; ++k) {
        // L_k(t) = prod_{m != k} (t - tau_m) / (tau_k - tau_m), expanded in powers of t
        double poly[4] = {1.0, 0.0, 0.0, 0.0};
        double denom = 1.0;
        int deg = 0;
        for (int m = 0; m < 4; ++m) {
          if (m == k) continue;
          for (int d = deg + 1; d >= 1; --d) poly[d] = poly[d - 1] - tau[m] * poly[d];
          poly[0] = -tau[m] * poly[0];
          ++deg;
          denom *= tau[k] - tau[m];
        }
        for (int m = 0; m < 4; ++m) c[m] += y[j0 + k] * poly[m] / denom;
      }
    }

    int nr_, nu_;
    double lr0_, dlr_, rlo_, rhi_;
    std::vector<double> coef_;   // [a][b][i][NCOEF], a, b radius nodes (symmetric), i v interval
    std::vector<double> drup_, fold_;
  };

}

#endif
