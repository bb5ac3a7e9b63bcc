/* ----------------------------------------------------------------------
   ftmodes: constant-suction toroidal capillary bridge (pendular state).

   pair_style gran model hertz tangential history cohesion capillary/toroidal [form_initial_bridges on|off]

   Meridian = circular arc of radius r_ext whose centre is r_int + r_ext from the axis;
   filling half-angles phi1, phi2 at the sphere centres; contact angle theta; gap D:
     (a) R1 sin(phi1) + r_ext sin(phi1+theta) = r_int + r_ext
     (b) R2 sin(phi2) + r_ext sin(phi2+theta) = r_int + r_ext
     (c) R1 (1-cos phi1) + R2 (1-cos phi2) + D = r_ext [cos(phi1+theta) + cos(phi2+theta)]
     (d) S = T (1/r_ext - 1/r_int)                                  (Young-Laplace)
   Gorge force F = S pi r_int^2 + 2 pi T r_int (attractive, along the line of centres).
   For a given phi1, (a)+(d) give r_ext (a quadratic), (a)=(b) gives phi2 and (c) gives D(phi1).
   D(phi1) rises from 0 to D_rup (the fold) and falls through 0 at phi1 = phi_0: the stable
   bridge is the root on [phi_fold, phi_0], where D decreases monotonically. Per bridge the fold,
   phi_0 and D_rup are computed once (at formation) and stored in the contact history; every step
   a bracketed Newton iteration warm-started from the last phi1 finds the current root.

   Sphere "1" is always the larger sphere of the pair (better conditioned; makes the stored phi1
   independent of the pair's i/j order). Properties (fix property/global):
     matricSuction  scalar      Pa, >= 0
     surfaceTension scalar      N/m
     contactAngle   peratomtype degrees, 0..90; a pair uses the mean of its two types' angles
   Walls are dry. Per-atom outputs (fix property/atom created by the model, filled every step):
     capillaryVolume   half the water volume of each bridge of the atom (sum over atoms = total)
     capillaryBridges  number of bridges of the atom (sum over atoms = 2 x number of bridges)
   See envs/liggghts/README.md.
------------------------------------------------------------------------- */

#ifdef COHESION_MODEL
COHESION_MODEL(COHESION_CAPILLARY_TOROIDAL,capillary/toroidal,10)
#else

#ifndef COHESION_MODEL_CAPILLARY_TOROIDAL_H_
#define COHESION_MODEL_CAPILLARY_TOROIDAL_H_

#include "contact_models.h"
#include "cohesion_model_base.h"
#include "global_properties.h"
#include "fix_property_atom.h"
#include "neighbor.h"
#include "atom.h"
#include "modify.h"
#include "comm.h"
#include "error.h"
#include <mpi.h>
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <vector>

namespace MODEL_PARAMS
{
    inline static ScalarProperty* createMatricSuctionToroidal(PropertyRegistry & registry, const char * caller, bool)
    {
        return MODEL_PARAMS::createScalarProperty(registry, "matricSuction", caller);
    }
}

namespace LIGGGHTS {
namespace ContactModels {

  /* ---- the bridge geometry (pure functions, no LIGGGHTS state) ---- */
  namespace CapillaryToroidal {

    // Geometry for one filling angle phi1. Only products of sines and cosines appear: the angles
    // phi1 + theta, phi2 and phi2 + theta enter through angle-addition formulas (one sincos per evaluation);
    // the angle phi2 itself is only needed for the water volume (phi2_of).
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

    // Once per bridge: locate the fold (max of D) and the D = 0 root of the stable branch.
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
      // golden-section refinement of the maximum of D
      double a = phi_hi * std::max(ibest - 1, 0) / n, c = phi_hi * std::min(ibest + 1, n) / n;
      if (a <= 0.0) a = 1e-9 * phi_hi;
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
      if (!(b.D_rup > 0.0)) return;
      // first grid point beyond the fold with D < 0 brackets phi_0
      int k0 = -1;
      for (int k = ibest + 1; k <= n; ++k) {
        if (!oks[k]) break;
        if (Ds[k] < 0.0) { k0 = k; break; }
      }
      if (k0 < 0) return;
      double lo = std::max(b.phi_fold, phi_hi * (k0 - 1) / n), hi = phi_hi * k0 / n, phi0;
      if (!solve_stable(p, lo, hi, 0.5 * (lo + hi), 0.0, b.phi_fold, 0.0, phi0, s)) return;  // full precision
      b.phi_0 = phi0;
      b.F0 = force(p, s.r_int);
      b.V0 = volume(p, phi0, s);
      b.ok = true;
    }
  }

  template<>
  class CohesionModel<COHESION_CAPILLARY_TOROIDAL> : public CohesionModelBase {

  public:
    // history layout (per contact, no sign flip on i/j swap)
    enum { H_STATE = 0, H_R1, H_R2, H_PHIFOLD, H_PHI0, H_DRUP, H_PHI, H_F0, H_V0, H_THETA, H_N };

    CohesionModel(LAMMPS * lmp, IContactHistorySetup * hsetup, class ContactModelBase * cmb) :
      CohesionModelBase(lmp, hsetup, cmb),
      suction_(0.0), tension_(0.0), contactAngle_(NULL),
      form_initial_(true), first_pass_done_(false), is_wall_(cmb->is_wall()),
      fix_volume_(NULL), fix_count_(NULL), history_offset_(0), required_cdf_(1.0), ntypes_(0)
    {
      static const char *names[H_N] = {"capBridgeState", "capR1", "capR2", "capPhiFold", "capPhi0",
                                       "capDrup", "capPhi", "capF0", "capV0", "capTheta"};
      for (int k = 0; k < H_N; ++k) {
        const int off = hsetup->add_history_value(names[k], "0");   // "0": no sign flip when i/j swap
        if (k == 0) history_offset_ = off;
        else if (off != history_offset_ + k)
          error->all(FLERR, "cohesion model capillary/toroidal: internal error (history values not contiguous)");
      }
      if (is_wall_ && comm->me == 0)
        error->warning(FLERR, "cohesion model capillary/toroidal: walls are dry (no bridges with walls)");
      // created at pair_style time so that an input can define computes on them before the first run
      if (!is_wall_) create_output_fixes();
    }

    void registerSettings(Settings & settings)
    {
      // on: at the first force evaluation after this pair_style, every pair within D_rup gets a bridge
      settings.registerOnOff("form_initial_bridges", form_initial_, true);
    }

    inline void postSettings(IContactHistorySetup *, ContactModelBase *) {}

    void connectToProperties(PropertyRegistry & registry)
    {
      registry.registerProperty("matricSuction", &MODEL_PARAMS::createMatricSuctionToroidal);
      registry.registerProperty("surfaceTension", &MODEL_PARAMS::createSurfaceTension);
      registry.registerProperty("contactAngle", &MODEL_PARAMS::createContactAngle);
      registry.connect("matricSuction", suction_, "cohesion_model capillary/toroidal");
      registry.connect("surfaceTension", tension_, "cohesion_model capillary/toroidal");
      registry.connect("contactAngle", contactAngle_, "cohesion_model capillary/toroidal");

      char msg[300];
      if (!(suction_ >= 0.0)) {
        snprintf(msg, sizeof msg, "cohesion model capillary/toroidal: matricSuction must be >= 0 Pa (got %g)", suction_);
        error->all(FLERR, msg);
      }
      if (!(tension_ > 0.0)) {
        snprintf(msg, sizeof msg, "cohesion model capillary/toroidal: surfaceTension must be > 0 N/m (got %g)", tension_);
        error->all(FLERR, msg);
      }
      const int nt = atom->ntypes;
      for (int t = 1; t <= nt; ++t) {
        if (contactAngle_[t] < 0.0 || contactAngle_[t] > 0.5 * M_PI + 1e-12) {
          snprintf(msg, sizeof msg, "cohesion model capillary/toroidal: contactAngle must be between 0 and 90 degrees (type %d: %g)",
                   t, contactAngle_[t] * 180.0 / M_PI);
          error->all(FLERR, msg);
        }
      }
      // mean contact angle of each type pair with its cosine and sine (no trigonometry per pair and step)
      ntypes_ = nt;
      theta_tab_.assign((nt + 1) * (nt + 1), 0.0);
      cth_tab_.assign((nt + 1) * (nt + 1), 1.0);
      sth_tab_.assign((nt + 1) * (nt + 1), 0.0);
      for (int ti = 1; ti <= nt; ++ti)
        for (int tj = 1; tj <= nt; ++tj) {
          const double th = 0.5 * (contactAngle_[ti] + contactAngle_[tj]);
          const int k = ti * (nt + 1) + tj;
          theta_tab_[k] = th; cth_tab_[k] = cos(th); sth_tab_[k] = sin(th);
        }
      if (force->cg_active())
        error->cg(FLERR, "cohesion model capillary/toroidal");

      create_output_fixes();

      // neighbor lists / surfacesClose must reach out to D_rup: D_rup/(R1+R2) is largest for the smallest
      // radii (lowest S R / T), so the corners of the present radius range bound it.
      double rmin_loc = 1e300, rmax_loc = 0.0, rmin, rmax;
      for (int i = 0; i < atom->nlocal; ++i) {
        rmin_loc = std::min(rmin_loc, atom->radius[i]);
        rmax_loc = std::max(rmax_loc, atom->radius[i]);
      }
      MPI_Allreduce(&rmin_loc, &rmin, 1, MPI_DOUBLE, MPI_MIN, world);
      MPI_Allreduce(&rmax_loc, &rmax, 1, MPI_DOUBLE, MPI_MAX, world);
      double theta_max = 0.0;
      for (int t = 1; t <= atom->ntypes; ++t) theta_max = std::max(theta_max, contactAngle_[t]);
      double ratio = 0.0;
      if (rmax > 0.0) {
        const double pairs[3][2] = {{rmin, rmin}, {rmax, rmin}, {rmax, rmax}};
        for (int k = 0; k < 3; ++k)
          for (int ith = 0; ith < 2; ++ith) {
            const double th = ith ? theta_max : 0.0;
            ratio = std::max(ratio, rupture_ratio(pairs[k][0], pairs[k][1], th));
          }
      } else {
        // no atoms yet: zero suction is the largest D_rup/(R1+R2) for any radius
        ratio = std::max(rupture_ratio(1.0, 1.0, 0.0, 0.0), rupture_ratio(1.0, 1.0, theta_max, 0.0));
      }
      required_cdf_ = 1.0 + 1.02 * ratio + 1e-6;
      neighbor->register_contact_dist_factor(required_cdf_);
    }

    void beginPass(SurfacesIntersectData & sidata, ForceData &, ForceData &)
    {
      if (is_wall_ || !sidata.computeflag) return;
      // Modify::setup() resets a just-created fix property/atom to its default value after the setup force
      // evaluation of the first run, which would zero these outputs at that run's step 0. They are set
      // here on every pass, so that reset is not needed.
      fix_volume_->just_created = 0;
      fix_count_->just_created = 0;
      double *vol = fix_volume_->vector_atom, *cnt = fix_count_->vector_atom;
      const int nlocal = atom->nlocal;
      for (int i = 0; i < nlocal; ++i) { vol[i] = 0.0; cnt[i] = 0.0; }
    }

    void endPass(SurfacesIntersectData & sidata, ForceData &, ForceData &)
    {
      if (!is_wall_ && sidata.computeflag) first_pass_done_ = true;
    }

    inline void endSurfacesIntersect(SurfacesIntersectData &, ForceData &, ForceData &) {}

    void surfacesIntersect(SurfacesIntersectData & sidata, ForceData & i_forces, ForceData & j_forces)
    {
      if (sidata.is_wall || !sidata.contact_history) return;   // walls are dry
      double * const h = &sidata.contact_history[history_offset_];
      CapillaryToroidal::Params p;
      make_params(sidata, p);
      if (h[H_STATE] != 1.0 || stale(h, p)) {
        if (!form(h, p, sidata.radsum)) return;
      }
      // in contact: the D = 0 bridge, added to the Hertz/Hooke force
      apply(sidata, sidata.en, h[H_F0], i_forces, j_forces);
      if (sidata.contact_flags) *sidata.contact_flags |= CONTACT_COHESION_MODEL;
      accumulate(sidata, h[H_V0]);
    }

    void surfacesClose(SurfacesCloseData & scdata, ForceData & i_forces, ForceData & j_forces)
    {
      if (scdata.is_wall || !scdata.contact_history) return;
      double * const h = &scdata.contact_history[history_offset_];
      const bool initial = form_initial_ && !first_pass_done_;
      if (h[H_STATE] != 1.0 && !initial) {
        if (scdata.contact_flags) *scdata.contact_flags &= ~CONTACT_COHESION_MODEL;
        return;
      }
      CapillaryToroidal::Params p;
      make_params(scdata, p);
      if (h[H_STATE] != 1.0 || stale(h, p)) {
        if (!form(h, p, scdata.radsum)) { h[H_STATE] = 0.0; return; }
      }
      const double r = sqrt(scdata.rsq);
      const double gap = r - scdata.radsum;
      if (gap >= h[H_DRUP]) {                 // rupture; re-forms only at the next contact
        h[H_STATE] = 0.0;
        if (scdata.contact_flags) *scdata.contact_flags &= ~CONTACT_COHESION_MODEL;
        return;
      }
      double F, V;
      if (gap <= 0.0) { F = h[H_F0]; V = h[H_V0]; }
      else {
        CapillaryToroidal::Shape s;
        double phi;
        // a Newton step below 1e-6 of the distance from the fold is taken without re-evaluating its
        // residual (truncation error <= 5e-13 of that distance; see solve_stable)
        const double newton_accept = 1e-6;
        if (!CapillaryToroidal::solve_stable(p, h[H_PHIFOLD], h[H_PHI0], h[H_PHI], gap, h[H_PHIFOLD], newton_accept,
                                             phi, s)) {
          h[H_STATE] = 0.0;                   // no root (within round-off of the fold): rupture
          if (scdata.contact_flags) *scdata.contact_flags &= ~CONTACT_COHESION_MODEL;
          return;
        }
        h[H_PHI] = phi;
        F = CapillaryToroidal::force(p, s.r_int);
        V = (scdata.computeflag && fix_volume_) ? CapillaryToroidal::volume(p, phi, s) : 0.0;
      }
      const double rinv = 1.0 / r;
      const double en[3] = {scdata.delta[0] * rinv, scdata.delta[1] * rinv, scdata.delta[2] * rinv};
      apply(scdata, en, F, i_forces, j_forces);
      scdata.has_force_update = true;
      if (scdata.contact_flags) *scdata.contact_flags |= CONTACT_COHESION_MODEL;
      accumulate(scdata, V);
    }

  private:
    // per-atom outputs: water volume share and bridge count (fix property/atom, IDs = property names)
    void create_output_fixes()
    {
      const char *names[2] = {"capillaryVolume", "capillaryBridges"};
      FixPropertyAtom **fixes[2] = {&fix_volume_, &fix_count_};
      for (int k = 0; k < 2; ++k) {
        *fixes[k] = static_cast<FixPropertyAtom*>(modify->find_fix_property(names[k], "property/atom", "scalar", 0, 0, "cohesion model capillary/toroidal", false));
        if (!*fixes[k]) {
          const char *arg[9] = {names[k], "all", "property/atom", names[k], "scalar", "no", "no", "no", "0."};
          *fixes[k] = modify->add_fix_property_atom(9, const_cast<char**>(arg), "cohesion model capillary/toroidal");
        }
      }
    }

    double rupture_ratio(double Ra, double Rb, double theta, double S = -1.0)
    {
      CapillaryToroidal::Params p;
      p.R1 = std::max(Ra, Rb); p.R2 = std::min(Ra, Rb);
      p.S = S < 0.0 ? suction_ : S; p.T = tension_;
      CapillaryToroidal::set_angle(p, theta);
      p.equal = (p.R1 == p.R2);
      CapillaryToroidal::Bridge0 b;
      CapillaryToroidal::characterise(p, b);
      return b.ok ? b.D_rup / (p.R1 + p.R2) : 0.0;
    }

    inline void make_params(const SurfacesCloseData & d, CapillaryToroidal::Params & p) const
    {
      p.R1 = std::max(d.radi, d.radj);
      p.R2 = std::min(d.radi, d.radj);
      p.equal = (p.R1 == p.R2);
      p.S = suction_;
      p.T = tension_;
      const int k = d.itype * (ntypes_ + 1) + d.jtype;
      p.theta = theta_tab_[k];
      p.cth = cth_tab_[k];
      p.sth = sth_tab_[k];
    }

    // radii changed (e.g. radius growth) since the bridge's constants were computed
    inline bool stale(const double * h, const CapillaryToroidal::Params & p) const
    {
      return h[H_R1] != p.R1 || h[H_R2] != p.R2 || h[H_THETA] != p.theta;
    }

    bool form(double * h, const CapillaryToroidal::Params & p, const double radsum)
    {
      CapillaryToroidal::Bridge0 b;
      CapillaryToroidal::characterise(p, b);
      if (!b.ok) { h[H_STATE] = 0.0; return false; }
      if (b.D_rup > (neighbor->contactDistanceFactor - 1.0) * radsum) {
        char msg[400];
        snprintf(msg, sizeof msg, "cohesion model capillary/toroidal: rupture distance %g of a bridge (R1=%g, R2=%g) exceeds the "
                 "contact distance; use 'neigh_modify contact_distance_factor %.4f' or larger", b.D_rup, p.R1, p.R2,
                 1.0 + 1.05 * b.D_rup / radsum);
        error->one(FLERR, msg);
      }
      h[H_STATE] = 1.0;
      h[H_R1] = p.R1; h[H_R2] = p.R2; h[H_THETA] = p.theta;
      h[H_PHIFOLD] = b.phi_fold; h[H_PHI0] = b.phi_0; h[H_DRUP] = b.D_rup;
      h[H_PHI] = b.phi_0; h[H_F0] = b.F0; h[H_V0] = b.V0;
      return true;
    }

    // attractive force F along the line of centres (en points from j to i)
    inline void apply(const SurfacesCloseData & d, const double * en, const double F, ForceData & i_forces, ForceData & j_forces)
    {
      const double fx = -F * en[0], fy = -F * en[1], fz = -F * en[2];
      i_forces.delta_F[0] += fx; i_forces.delta_F[1] += fy; i_forces.delta_F[2] += fz;
      j_forces.delta_F[0] -= fx; j_forces.delta_F[1] -= fy; j_forces.delta_F[2] -= fz;
    }

    inline void accumulate(const SurfacesCloseData & d, const double V)
    {
      if (!d.computeflag) return;      // compute pair/gran/local re-evaluates forces: count once
      double *vol = fix_volume_->vector_atom, *cnt = fix_count_->vector_atom;
      const int nlocal = atom->nlocal;
      if (d.i < nlocal) { vol[d.i] += 0.5 * V; cnt[d.i] += 1.0; }
      if (d.j < nlocal) { vol[d.j] += 0.5 * V; cnt[d.j] += 1.0; }
    }

    double suction_, tension_;
    double *contactAngle_;
    bool form_initial_, first_pass_done_, is_wall_;
    FixPropertyAtom *fix_volume_, *fix_count_;
    int history_offset_;
    double required_cdf_;
    int ntypes_;
    std::vector<double> theta_tab_, cth_tab_, sth_tab_;   // per type pair (ti * (ntypes + 1) + tj)
  };

}
}

#endif // COHESION_MODEL_CAPILLARY_TOROIDAL_H_
#endif
