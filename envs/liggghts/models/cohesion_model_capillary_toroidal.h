/* ----------------------------------------------------------------------
   ftmodes: constant-suction toroidal capillary bridge (pendular state).

   pair_style gran model hertz tangential history cohesion capillary/toroidal
              [form_initial_bridges on|off] [capillary_table on|off]

   The bridge geometry (equations, solver, table) is in capillary_toroidal_geometry.h.
   Per bridge: a bridge forms when two particles touch (or, with form_initial_bridges on, at the first
   force evaluation after this pair_style for every pair within its rupture distance D_rup), persists
   while the gap is below D_rup, and breaks beyond it (re-forms only at the next contact).

   capillary_table on (default): force and water volume from a table built at a run's init for the
   radius range present (uniform in ln R, cubic interpolation in R1, R2 and v ~ sqrt(1 - D/D_rup), see the
   geometry header); its error against the exact solution is checked at init and printed (~1e-9 in the
   force, ~5e-9 in the volume for the study's radii; above 1e-7 the model uses the exact solution). D_rup is
   exact per bridge. A bridge caches the two cubics (force, volume) of the v interval it is in, so a step
   apart costs two cubic evaluations and one square root; in contact, one multiplication.
   capillary_table off: the exact solution every step (bracketed Newton, warm-started from the bridge's
   last filling angle).

   Properties (fix property/global):
     matricSuction  scalar      Pa, >= 0
     surfaceTension scalar      N/m
     contactAngle   peratomtype degrees, 0..90; a pair uses the mean of its two types' angles
   Walls are dry. Per-atom outputs (fix property/atom created by the model, filled every step):
     capillaryVolume   half the water volume of each bridge of the atom (sum over atoms = total)
     capillaryBridges  number of bridges of the atom (sum over atoms = 2 x number of bridges)
     capillaryVirial   half of F r of each bridge of the atom (F its attractive force, r the centre distance;
                       in contact r = R1 + R2, ignoring the overlap): sum over atoms = sum over bridges of F r,
                       the capillary share of the pair virial's trace. Adding it back to the trace leaves the
                       contact (elastic + damping) forces, the scale of the wet UFR (ftmodes.protocol.wet)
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
#include "update.h"
#include "force.h"
#include "pair_gran.h"
#include "capillary_toroidal_geometry.h"
#include <mpi.h>
#include <cmath>
#include <cstdio>
#include <algorithm>
#include <vector>
#include <cstring>
#include <string>

namespace MODEL_PARAMS
{
    inline static ScalarProperty* createMatricSuctionToroidal(PropertyRegistry & registry, const char * caller, bool)
    {
        return MODEL_PARAMS::createScalarProperty(registry, "matricSuction", caller);
    }
}

namespace LIGGGHTS {
namespace ContactModels {

  template<>
  class CohesionModel<COHESION_CAPILLARY_TOROIDAL> : public CohesionModelBase {

    typedef FtmodesCapillary::Params Params;
    typedef FtmodesCapillary::Shape Shape;
    typedef FtmodesCapillary::Table Table;

  public:
    // Contact history of one pair (no sign flip on i/j swap), 8 values:
    //   H_B     1 / (r_rup^2 - R^2) of the bridge (R = R1 + R2, r_rup = R + D_rup); 0 = no bridge.
    //           Table variable v^2 = 1 - (r^2 - R^2) H_B: rupture at v^2 <= 0 (see the geometry header)
    //   H_RSUM  R1 + R2 when the bridge's constants were computed (radius changes make them stale)
    //   H_KEY   key_base(type pair) + k, the state of the bridge:
    //           k = 0..NU-1 (apart): table bridge with the cubics of v interval k cached (H_G0, H_V0, H_P);
    //           k = NU (exact): exact bridge (H_G0 = F0, H_V0 = V0 at contact, H_P..+2 = phi, phi_fold, phi_0);
    //           k = NU+1 (contact): table bridge in contact, cubics of interval NU-1 cached; its volume and
    //           count are held in the per-atom account (below).
    //           Any other value (another generation of properties/table, another contact angle) = stale.
    //   H_G0    constant term of the cached cubic of G = F / r (the force vector is -G delta apart, no square
    //           root or division; in contact F = G0 (R1 + R2)), at the upper end of the interval
    //   H_V0    constant term of the cached cubic of the water volume
    //   H_P..+2 the other six coefficients (G1 G2 G3 V1 V2 V3) as floats, two per value: they are at most
    //           ~1/NU of G0, V0, so float rounding adds < 1e-9 relative (less history to stream per pair)
    enum { H_B = 0, H_RSUM, H_KEY, H_G0, H_V0, H_P, H_N = H_P + 3 };
    enum { X_PHI = H_P, X_PHIFOLD, X_PHI0 };   // exact bridges

    // Per-atom outputs. A bridge in contact (state k = NU+1) changes neither its force nor its water, so its
    // share of the atoms' volume and count is kept in a per-atom account (fix property/atom
    // capillaryAccount, moves with the atoms) when it enters contact and taken out when it leaves; the
    // account is rebuilt from scratch in every setup force evaluation (each run's start, after the
    // neighbor lists are rebuilt), so restarts, re-issued pair styles or deleted atoms cannot leave stale
    // entries. Each pass the outputs are the account plus the bridges apart (and exact bridges) of that pass.

    CohesionModel(LAMMPS * lmp, IContactHistorySetup * hsetup, class ContactModelBase * cmb) :
      CohesionModel(lmp, hsetup, cmb, "capillary/toroidal") {}

    virtual ~CohesionModel() {}

  protected:
    // `law`: the model's name in messages. capillary/exact (cohesion_model_capillary_exact.h) is this model
    // with another source of the bridge (its table and rupture distance): the hooks form(), build_tables(),
    // max_rupture_ratio() and law_unchanged() below.
    CohesionModel(LAMMPS * lmp, IContactHistorySetup * hsetup, class ContactModelBase * cmb, const char * law) :
      CohesionModelBase(lmp, hsetup, cmb),
      law_(law), caller_(std::string("cohesion model ") + law),
      suction_(0.0), tension_(0.0), contactAngle_(NULL),
      form_initial_(true), use_table_(true), first_pass_done_(false), is_wall_(cmb->is_wall()),
      fix_volume_(NULL), fix_count_(NULL), fix_virial_(NULL), history_offset_(0), required_cdf_(1.0), ntypes_(0),
      generation_(0), nkeys_(1)
    {
      static const char *names[H_N] = {"capInvSpan", "capRsum", "capKey", "capG0", "capV0", "capP0", "capP1",
                                       "capP2"};
      for (int k = 0; k < H_N; ++k) {
        const int off = hsetup->add_history_value(names[k], "0");   // "0": no sign flip when i/j swap
        if (k == 0) history_offset_ = off;
        else if (off != history_offset_ + k)
          error->all(FLERR, (caller_ + ": internal error (history values not contiguous)").c_str());
      }
      if (is_wall_ && comm->me == 0)
        error->warning(FLERR, (caller_ + ": walls are dry (no bridges with walls)").c_str());
      // created at pair_style time so that an input can define computes on them before the first run
      if (!is_wall_) create_output_fixes();
    }

  public:

    void registerSettings(Settings & settings)
    {
      // on: at the first force evaluation after this pair_style, every pair within D_rup gets a bridge
      settings.registerOnOff("form_initial_bridges", form_initial_, true);
      // on: force and volume from the table; off: exact solution every step
      settings.registerOnOff("capillary_table", use_table_, true);
    }

    inline void postSettings(IContactHistorySetup *, ContactModelBase *) {}

    void connectToProperties(PropertyRegistry & registry)
    {
      registry.registerProperty("matricSuction", &MODEL_PARAMS::createMatricSuctionToroidal);
      registry.registerProperty("surfaceTension", &MODEL_PARAMS::createSurfaceTension);
      registry.registerProperty("contactAngle", &MODEL_PARAMS::createContactAngle);
      const std::string connector = std::string("cohesion_model ") + law_;
      registry.connect("matricSuction", suction_, connector.c_str());
      registry.connect("surfaceTension", tension_, connector.c_str());
      registry.connect("contactAngle", contactAngle_, connector.c_str());

      char msg[300];
      if (!(suction_ >= 0.0)) {
        snprintf(msg, sizeof msg, "%s: matricSuction must be >= 0 Pa (got %g)", caller_.c_str(), suction_);
        error->all(FLERR, msg);
      }
      if (!(tension_ > 0.0)) {
        snprintf(msg, sizeof msg, "%s: surfaceTension must be > 0 N/m (got %g)", caller_.c_str(), tension_);
        error->all(FLERR, msg);
      }
      const int nt = atom->ntypes;
      // contactAngle holds the types up to the largest one in use (by atoms or fixes such as walls), not
      // atom->ntypes: a type above it has no particle at this init, and its pairs get the first angle
      const int nt_used = std::min(nt, registry.max_type());
      for (int t = 1; t <= nt_used; ++t) {
        if (contactAngle_[t] < 0.0 || contactAngle_[t] > 0.5 * M_PI + 1e-12) {
          snprintf(msg, sizeof msg, "%s: contactAngle must be between 0 and 90 degrees (type %d: %g)",
                   caller_.c_str(), t, contactAngle_[t] * 180.0 / M_PI);
          error->all(FLERR, msg);
        }
      }
      if (force->cg_active())
        error->cg(FLERR, caller_.c_str());

      // mean contact angle of each type pair, and the distinct angles (one table each)
      std::vector<double> theta_pair((nt + 1) * (nt + 1), 0.0), angles;
      std::vector<int> angle_of_pair((nt + 1) * (nt + 1), 0);
      for (int ti = 1; ti <= nt_used; ++ti)
        for (int tj = 1; tj <= nt_used; ++tj) {
          const double th = 0.5 * (contactAngle_[ti] + contactAngle_[tj]);
          const int k = ti * (nt + 1) + tj;
          theta_pair[k] = th;
          size_t a = 0;
          while (a < angles.size() && angles[a] != th) ++a;
          if (a == angles.size()) angles.push_back(th);
          angle_of_pair[k] = (int)a;
        }
      for (int ti = 1; ti <= nt; ++ti)
        for (int tj = 1; tj <= nt; ++tj)
          if (ti > nt_used || tj > nt_used) theta_pair[ti * (nt + 1) + tj] = angles[0];   // index 0 already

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
      for (int t = 1; t <= nt_used; ++t) theta_max = std::max(theta_max, contactAngle_[t]);
      const double ratio = max_rupture_ratio(rmin, rmax, theta_max, angles);
      required_cdf_ = 1.0 + 1.02 * ratio + 1e-6;
      neighbor->register_contact_dist_factor(required_cdf_);

      // tables: rebuilt (and all bridges' cached constants invalidated) only when something changed
      const bool same = (suction_ == built_suction_ && tension_ == built_tension_ && angles == angles_ &&
                         theta_pair == theta_pair_ && law_unchanged(rmin, rmax));
      // stride of the contact history (all models' values) of consecutive pairs, for the prefetch below
      PairGran * const pg = static_cast<PairGran*>(force->pair_match("gran", 0));
      history_stride_ = pg ? pg->dnum() : 0;
      if (is_wall_ || (same && generation_ > 0)) return;
      ++generation_;
      built_suction_ = suction_; built_tension_ = tension_; built_use_table_ = use_table_;
      angles_ = angles; theta_pair_ = theta_pair; angle_of_pair_ = angle_of_pair;
      ntypes_ = nt;
      cth_pair_.assign(theta_pair.size(), 1.0);
      sth_pair_.assign(theta_pair.size(), 0.0);
      for (size_t k = 0; k < theta_pair.size(); ++k) { cth_pair_[k] = cos(theta_pair[k]); sth_pair_[k] = sin(theta_pair[k]); }
      nkeys_ = (int)angles.size();
      key_base_.assign(theta_pair.size(), 0.0);
      for (size_t k = 0; k < theta_pair.size(); ++k)
        key_base_[k] = ((double)generation_ * nkeys_ + angle_of_pair_[k]) * (NU + 2);
      single_angle_ = (nkeys_ == 1);
      key_base_single_ = (double)generation_ * nkeys_ * (NU + 2);
      tables_.assign(angles.size(), Table());
      table_rmin_ = table_rmax_ = 0.0;
      if (use_table_ && rmax > 0.0) build_tables(rmin, rmax);
    }

    void beginPass(SurfacesIntersectData & sidata, ForceData &, ForceData &)
    {
      if (is_wall_ || !sidata.computeflag) return;
      // Modify::setup() resets a just-created fix property/atom to its default value after the setup force
      // evaluation of the first run, which would zero these outputs at that run's step 0. They are set
      // at the end of every pass, so that reset is not needed.
      fix_volume_->just_created = 0;
      fix_count_->just_created = 0;
      fix_virial_->just_created = 0;
      const int nlocal = atom->nlocal;
      double ** const account = fix_account_->array_atom;
      double * const account_virial = fix_account_virial_->vector_atom;
      fix_account_->just_created = 0;
      fix_account_virial_->just_created = 0;
      resync_ = update->setupflag || !first_pass_done_;
      if (resync_) {                           // rebuilt by this pass (see the per-atom outputs above)
        for (int i = 0; i < nlocal; ++i) account[i][0] = account[i][1] = account_virial[i] = 0.0;
        contact_offset_ = -1e300;              // no bridge takes the contact fast path in this pass
      }
      // this pass's outputs, volume, count and virial of atom i interleaved, copied out in endPass
      acc_.resize(ACC * (size_t)nlocal);
      for (int i = 0; i < nlocal; ++i) {
        acc_[ACC * i] = account[i][0]; acc_[ACC * i + 1] = account[i][1]; acc_[ACC * i + 2] = account_virial[i];
      }
      acc_ptr_ = acc_.data();
      nacc_ = nlocal;
    }

    void endPass(SurfacesIntersectData & sidata, ForceData &, ForceData &)
    {
      if (is_wall_ || !sidata.computeflag) return;
      first_pass_done_ = true;
      resync_ = false;
      contact_offset_ = NU + 1;
      double *vol = fix_volume_->vector_atom, *cnt = fix_count_->vector_atom, *vir = fix_virial_->vector_atom;
      const int n = std::min(nacc_, atom->nlocal);
      for (int i = 0; i < n; ++i) { vol[i] = acc_[ACC * i]; cnt[i] = acc_[ACC * i + 1]; vir[i] = acc_[ACC * i + 2]; }
    }

    inline void endSurfacesIntersect(SurfacesIntersectData &, ForceData &, ForceData &) {}

    void surfacesIntersect(SurfacesIntersectData & sidata, ForceData & i_forces, ForceData & j_forces)
    {
      if (sidata.is_wall || !sidata.contact_history) return;   // walls are dry
      double * const h = &sidata.contact_history[history_offset_];
      prefetch_next(h);
      if (h[H_KEY] == contact_key(sidata) && h[H_RSUM] == sidata.radsum) {
        // table bridge in contact (k = NU+1): its force at D = 0 added to the Hertz/Hooke force; its water
        // is in the per-atom account. (The normal model's contact flag keeps the history of touching pairs;
        // ours is set while the pair is apart, in surfacesClose.)
        apply(sidata.en, h[H_G0] * sidata.radsum, i_forces, j_forces);
        return;
      }
      intersect_slow(h, sidata, i_forces, j_forces);
    }

    void surfacesClose(SurfacesCloseData & scdata, ForceData & i_forces, ForceData & j_forces)
    {
      if (scdata.is_wall || !scdata.contact_history) return;
      double * const h = &scdata.contact_history[history_offset_];
      prefetch_next(h);
      const double B = h[H_B];
      if (!(B > 0.0)) {                        // no bridge: one compare, except for the initial wetting
        if (form_initial_ && !first_pass_done_) close_slow(h, scdata, i_forces, j_forces);
        return;
      }
      const double key = h[H_KEY] - key_base(scdata);
      const double q = (scdata.rsq - scdata.radsum * scdata.radsum) * B;   // 1 - v^2; rupture at q >= 1
      if (h[H_RSUM] == scdata.radsum && key >= 0.0 && key < (double)NU && q < 1.0) {
        int i; double t;
        locate(sqrt(1.0 - q), i, t);
        if (key == (double)i) {               // table bridge, cached interval
          double G, V;
          cubics(h, t - 1.0, G, V);
          close_force(scdata, G, V, i_forces, j_forces);
          return;
        }
      }
      close_slow(h, scdata, i_forces, j_forces);
    }

  protected:
    // --- the law's hooks (capillary/exact overrides them) ---
    // D_rup / (R1 + R2) that the neighbor lists must reach, for the radius range present (rmax = 0: no atoms)
    virtual double max_rupture_ratio(const double rmin, const double rmax, const double theta_max,
                                     const std::vector<double> &)
    {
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
      return ratio;
    }

    // the law's own state (beyond S, T and the angles) is what the present tables were built for
    virtual bool law_unchanged(const double rmin, const double rmax)
    {
      return use_table_ == built_use_table_ &&
             (!use_table_ || rmax <= 0.0 || (rmin >= table_rmin_ && rmax <= table_rmax_));
    }

    static const int NU = 128;                  // v intervals of the table
    // table resolution: ln R node spacing 0.0125 (R1, R2), at most 64 nodes per radius axis
    static double table_dlr() { return 0.0125; }
    static const int TABLE_NR_MAX = 64;

    inline void locate(const double v, int &i, double &t) const
    {
      const double s = v * NU;
      i = (int)s;
      if (i >= NU) i = NU - 1;
      t = s - i;
    }

    // The next pair's history (the next row of the neighbor list's history array) is usually read next:
    // prefetching it hides the cache miss of its first touch (which is ours: the cohesion model runs before
    // the tangential one).
    inline void prefetch_next(const double * h) const
    {
      __builtin_prefetch(h + history_stride_);
      __builtin_prefetch(h + history_stride_ + 7);
    }

    static inline void clear(double * h)
    {
      h[H_B] = 0.0;
      h[H_KEY] = -1.0;                         // no key matches: the contact fast path re-forms
    }

    void rupture(double * h, SurfacesCloseData & d)
    {
      clear(h);
      if (d.contact_flags) *d.contact_flags &= ~CONTACT_COHESION_MODEL;
    }

    inline double key_base(const SurfacesCloseData & d) const
    {
      return single_angle_ ? key_base_single_ : key_base_[d.itype * (ntypes_ + 1) + d.jtype];
    }

    inline double contact_key(const SurfacesCloseData & d) const
    {
      return (single_angle_ ? key_base_single_ : key_base_[d.itype * (ntypes_ + 1) + d.jtype]) + contact_offset_;
    }

    // add (sign 1) or take out (sign -1) the half volume, count and half virial of a bridge in contact (its
    // constants in h: force G0 (R1 + R2) at r = R1 + R2 of when it entered, so that taking out matches)
    void account(const SurfacesCloseData & d, const double * h, const double sign)
    {
      const double half_volume = 0.5 * h[H_V0], half_virial = 0.5 * h[H_G0] * h[H_RSUM] * h[H_RSUM];
      double ** const a = fix_account_->array_atom;
      double * const av = fix_account_virial_->vector_atom;
      const int nlocal = atom->nlocal;
      if (d.i < nlocal) { a[d.i][0] += sign * half_volume; a[d.i][1] += sign; av[d.i] += sign * half_virial; }
      if (d.j < nlocal) { a[d.j][0] += sign * half_volume; a[d.j][1] += sign; av[d.j] += sign * half_virial; }
      if (d.computeflag) {                     // and to this pass's outputs
        double * const acc = acc_ptr_;
        if (d.i < nacc_) { acc[ACC * d.i] += sign * half_volume; acc[ACC * d.i + 1] += sign; acc[ACC * d.i + 2] += sign * half_virial; }
        if (d.j < nacc_) { acc[ACC * d.j] += sign * half_volume; acc[ACC * d.j + 1] += sign; acc[ACC * d.j + 2] += sign * half_virial; }
      }
    }

    // the cached cubics (H_G0, H_V0, H_P) at s = t - 1
    static inline void cubics(const double * h, const double s, double & G, double & V)
    {
      float c[6];
      memcpy(c, &h[H_P], sizeof c);
      G = ((c[2] * s + c[1]) * s + c[0]) * s + h[H_G0];
      V = ((c[5] * s + c[4]) * s + c[3]) * s + h[H_V0];
    }

    static inline void store_cubics(double * h, const double * c)
    {
      h[H_G0] = c[Table::C_G0];
      h[H_V0] = c[Table::C_V0];
      const float f[6] = {(float)c[Table::C_G1], (float)c[Table::C_G1 + 1], (float)c[Table::C_G1 + 2],
                          (float)c[Table::C_V1], (float)c[Table::C_V1 + 1], (float)c[Table::C_V1 + 2]};
      memcpy(&h[H_P], f, sizeof f);
    }

    // the bridge's constants are of the contact state (any generation): its account entry is H_V0
    inline static bool was_in_contact(const double * h)
    {
      return h[H_B] > 0.0 && h[H_KEY] >= 0.0 && fmod(h[H_KEY], (double)(NU + 2)) == (double)(NU + 1);
    }

    // attractive capillary force G r along the line of centres for a pair that does not touch
    inline void close_force(SurfacesCloseData & d, const double G, const double V, ForceData & i_forces,
                            ForceData & j_forces)
    {
      const double fx = -G * d.delta[0], fy = -G * d.delta[1], fz = -G * d.delta[2];
      i_forces.delta_F[0] += fx; i_forces.delta_F[1] += fy; i_forces.delta_F[2] += fz;
      j_forces.delta_F[0] -= fx; j_forces.delta_F[1] -= fy; j_forces.delta_F[2] -= fz;
      d.has_force_update = true;
      if (d.contact_flags) *d.contact_flags |= CONTACT_COHESION_MODEL;   // keeps the history at rebuilds
      accumulate(d, V, G * d.rsq);             // F r = G r^2
    }

    __attribute__((noinline))
    void intersect_slow(double * h, SurfacesIntersectData & d, ForceData & i_forces, ForceData & j_forces)
    {
      double F, V;
      const int r = bridge_slow(h, d, 0.0, true, F, V);
      if (r == NO_BRIDGE) return;
      apply(d.en, F, i_forces, j_forces);
      if (r == APPLY_AND_COUNT) accumulate(d, V, F * d.radsum);   // in contact: r = R1 + R2, as in the account
    }

    __attribute__((noinline))
    void close_slow(double * h, SurfacesCloseData & d, ForceData & i_forces, ForceData & j_forces)
    {
      double G, V;
      if (bridge_slow(h, d, sqrt(d.rsq) - d.radsum, false, G, V) == APPLY_AND_COUNT)
        close_force(d, G, V, i_forces, j_forces);
    }

    inline void make_params(const SurfacesCloseData & d, const int tp, Params & p) const
    {
      FtmodesCapillary::set_radii(p, d.radi, d.radj);
      p.S = suction_;
      p.T = tension_;
      p.theta = theta_pair_[tp];
      p.cth = cth_pair_[tp];
      p.sth = sth_pair_[tp];
    }

    // Everything but the two fast paths: forming a bridge (at contact, or every pair within D_rup at the
    // first pass with form_initial_bridges on), stale constants, a table bridge entering another v
    // interval or entering/leaving contact, exact bridges, rupture. gap <= 0 with contact = true: in
    // contact. Returns NO_BRIDGE (now), APPLY_AND_COUNT (this pass's volume V, and in contact the force F,
    // apart G = F / r) or APPLY (contact force F; the bridge is in the per-atom account).
    enum { NO_BRIDGE = 0, APPLY_AND_COUNT, APPLY };
    __attribute__((noinline))
    int bridge_slow(double * h, SurfacesCloseData & d, const double gap, const bool contact,
                    double & F, double & V)
    {
      const int tp = d.itype * (ntypes_ + 1) + d.jtype;
      const double kb = key_base_[tp];
      double k = h[H_KEY] - kb;
      if (!(h[H_B] > 0.0) || h[H_RSUM] != d.radsum || !(k >= 0.0 && k <= (double)(NU + 1))) {
        if (was_in_contact(h) && !resync_) account(d, h, -1.0);   // stale
        if (!form(h, d, tp, gap)) {
          if (!contact) rupture(h, d);
          return NO_BRIDGE;
        }
        k = h[H_KEY] - kb;
      }
      if (k == (double)(NU + 1)) {
        if (contact) {                         // the account is being rebuilt (resync): enter it again
          account(d, h, 1.0);
          F = h[H_G0] * d.radsum;
          return APPLY;
        }
        if (!resync_) account(d, h, -1.0);   // leaves contact
        k = NU - 1;                            // apart; the cubics of interval NU-1 are cached
        h[H_KEY] = kb + k;
      }
      const double v2 = contact ? 1.0 : 1.0 - (d.rsq - d.radsum * d.radsum) * h[H_B];
      if (!(v2 > 0.0)) { rupture(h, d); return NO_BRIDGE; }
      Params p;
      make_params(d, tp, p);
      if (k < (double)NU) {                    // table bridge: cubics of the current interval
        int i; double t;
        locate(sqrt(v2), i, t);
        if (k != (double)i) {
          const Table & tab = tables_[angle_of_pair_[tp]];
          Table::Stencil st;
          if (!tab.stencil(p.R1, p.R2, st)) {
            // radii changed with their sum (not seen by the staleness check): exact bridge with new constants
            clear(h);
            return bridge_slow(h, d, gap, contact, F, V);
          }
          double c[Table::NCOEF];
          tab.collapse(st, i, d.radsum, c);
          store_cubics(h, c);
        }
        if (contact) {                         // enters contact: into the account
          h[H_KEY] = kb + (NU + 1);
          account(d, h, 1.0);
          F = h[H_G0] * d.radsum;
          return APPLY;
        }
        h[H_KEY] = kb + i;
        cubics(h, t - 1.0, F, V);
        return APPLY_AND_COUNT;
      }
      double * const x = h;                                   // exact bridge
      if (gap <= 0.0) { F = contact ? x[H_G0] : x[H_G0] / sqrt(d.rsq); V = x[H_V0]; return APPLY_AND_COUNT; }
      Shape s;
      double phi;
      // a Newton step below 1e-6 of the distance from the fold is taken without re-evaluating its
      // residual (truncation error <= 5e-13 of that distance; see solve_stable)
      const double newton_accept = 1e-6;
      if (!FtmodesCapillary::solve_stable(p, x[X_PHIFOLD], x[X_PHI0], x[X_PHI], gap, x[X_PHIFOLD], newton_accept, phi, s)) {
        rupture(h, d);                         // no root (within round-off of the fold)
        return NO_BRIDGE;
      }
      x[X_PHI] = phi;
      F = FtmodesCapillary::force(p, s.r_int) / sqrt(d.rsq);   // apart: G = F / r
      V = d.computeflag ? FtmodesCapillary::volume(p, phi, s) : 0.0;
      return APPLY_AND_COUNT;
    }

    // New bridge (or constants recomputed) at gap `gap` (<= 0: contact). Sets H_B, H_RSUM, H_KEY and H_G0..
    // (the cubics of the interval of the present gap, or the exact constants). Returns false (and no
    // bridge) if the gap is beyond D_rup (only possible for the initial wetting) or no bridge exists.
    virtual bool form(double * h, const SurfacesCloseData & d, const int tp, const double gap)
    {
      Params p;
      make_params(d, tp, p);
      const Table * tab = tables_.empty() ? NULL : &tables_[angle_of_pair_[tp]];
      Table::Stencil st;
      const bool tabulated = use_table_ && tab && tab->stencil(p.R1, p.R2, st);
      double phi_fold = 0.0, D_rup = 0.0;
      FtmodesCapillary::Bridge0 b;
      b.ok = false;
      bool have_fold = false;
      if (tabulated) {
        // exact fold from the table's estimate (a few evaluations instead of a full characterisation)
        double guess, drup_guess;
        tab->fold_guess(st, guess, drup_guess);
        for (double w = 1e-2; w < 0.2 && !have_fold; w *= 4.0)
          have_fold = FtmodesCapillary::refine_fold(p, guess * (1.0 - w), guess * (1.0 + w), phi_fold, D_rup);
      }
      if (!have_fold) {
        FtmodesCapillary::characterise(p, b);
        if (!b.ok) { clear(h); return false; }
        phi_fold = b.phi_fold; D_rup = b.D_rup;
      }
      if (!start_bridge(h, d, p, gap, D_rup)) return false;
      if (tabulated) {
        cache_interval(h, d, tp, *tab, st);
      } else {
        if (!b.ok) {
          FtmodesCapillary::characterise(p, b);
          if (!b.ok) { clear(h); return false; }
        }
        h[X_PHI] = b.phi_0; h[X_PHIFOLD] = b.phi_fold; h[X_PHI0] = b.phi_0;
        h[H_G0] = b.F0; h[H_V0] = b.V0;
        h[H_KEY] = key_base_[tp] + NU;
      }
      return true;
    }

    // A bridge of rupture distance D_rup at gap `gap`: false (and no bridge) beyond it; else H_B, H_RSUM set.
    bool start_bridge(double * h, const SurfacesCloseData & d, const Params & p, const double gap, const double D_rup)
    {
      if (!(D_rup > 0.0) || gap >= D_rup) { clear(h); return false; }
      if (D_rup > (neighbor->contactDistanceFactor - 1.0) * d.radsum) {
        char msg[400];
        snprintf(msg, sizeof msg, "%s: rupture distance %g of a bridge (R1=%g, R2=%g) exceeds the "
                 "contact distance; use 'neigh_modify contact_distance_factor %.4f' or larger", caller_.c_str(), D_rup,
                 p.R1, p.R2, 1.0 + 1.05 * D_rup / d.radsum);
        error->one(FLERR, msg);
      }
      h[H_B] = FtmodesCapillary::inverse_rupture_span(d.radsum, D_rup);
      h[H_RSUM] = d.radsum;
      return true;
    }

    // a table bridge: the cubics of the v interval of its present gap, and its key
    void cache_interval(double * h, const SurfacesCloseData & d, const int tp, const Table & tab,
                        const Table::Stencil & st)
    {
      const double v2 = 1.0 - (std::max(d.rsq, d.radsum * d.radsum) - d.radsum * d.radsum) * h[H_B];
      int i; double t;
      locate(sqrt(std::max(v2, 0.0)), i, t);
      double c[Table::NCOEF];
      tab.collapse(st, i, d.radsum, c);
      store_cubics(h, c);
      h[H_KEY] = key_base_[tp] + i;
    }

    virtual void build_tables(const double rmin, const double rmax)
    {
      for (size_t a = 0; a < angles_.size(); ++a) {
        Params p0;
        p0.S = suction_; p0.T = tension_;
        FtmodesCapillary::set_angle(p0, angles_[a]);
        Table &tab = tables_[a];
        char msg[400];
        if (!tab.build(p0, rmin, rmax, table_dlr(), NU, TABLE_NR_MAX)) {
          tab = Table();
          snprintf(msg, sizeof msg, "cohesion model capillary/toroidal: no table for contact angle %g deg (a node bridge "
                   "could not be solved); using the exact solution", angles_[a] * 180.0 / M_PI);
          if (comm->me == 0) error->warning(FLERR, msg);
          continue;
        }
        double errF, errV;
        tab.self_check(p0, errF, errV);
        const bool good = errF <= 1e-7 && errV <= 1e-7;
        snprintf(msg, sizeof msg, "capillary/toroidal: table for contact angle %g deg, radii %g..%g m: %d x %d radius nodes, "
                 "%d v intervals, %.1f MB; max relative error against the exact solution at check points: "
                 "force %.1e, volume %.1e%s\n", angles_[a] * 180.0 / M_PI, rmin, rmax, tab.nr(), tab.nr(), NU,
                 tab.bytes() / 1e6, errF, errV, good ? "" : " (too large: using the exact solution)");
        if (comm->me == 0) {
          if (screen) fputs(msg, screen);
          if (logfile) fputs(msg, logfile);
        }
        if (!good) { tab = Table(); continue; }
        table_rmin_ = tab.rmin(); table_rmax_ = tab.rmax();   // the grid's range (>= [rmin, rmax])
      }
      if (table_rmax_ <= 0.0) { table_rmin_ = rmin; table_rmax_ = rmax; }   // no usable table: do not retry
    }

    // per-atom outputs: water volume share and bridge count (fix property/atom, IDs = property names)
    void create_output_fixes()
    {
      fix_account_ = static_cast<FixPropertyAtom*>(modify->find_fix_property("capillaryAccount", "property/atom", "vector", 2, 0, caller_.c_str(), false));
      if (!fix_account_) {
        const char *arg[10] = {"capillaryAccount", "all", "property/atom", "capillaryAccount", "vector", "no", "no", "no", "0.", "0."};
        fix_account_ = static_cast<FixPropertyAtom*>(modify->add_fix_property_atom(10, const_cast<char**>(arg), caller_.c_str()));
      }
      // the account's virial is a fix of its own: restarts written before it existed hold a 2-vector account
      const char *names[4] = {"capillaryVolume", "capillaryBridges", "capillaryVirial", "capillaryAccountVirial"};
      FixPropertyAtom **fixes[4] = {&fix_volume_, &fix_count_, &fix_virial_, &fix_account_virial_};
      for (int k = 0; k < 4; ++k) {
        *fixes[k] = static_cast<FixPropertyAtom*>(modify->find_fix_property(names[k], "property/atom", "scalar", 0, 0, caller_.c_str(), false));
        if (!*fixes[k]) {
          const char *arg[9] = {names[k], "all", "property/atom", names[k], "scalar", "no", "no", "no", "0."};
          *fixes[k] = modify->add_fix_property_atom(9, const_cast<char**>(arg), caller_.c_str());
        }
      }
    }

    double rupture_ratio(double Ra, double Rb, double theta, double S = -1.0)
    {
      Params p;
      FtmodesCapillary::set_radii(p, Ra, Rb);
      p.S = S < 0.0 ? suction_ : S; p.T = tension_;
      FtmodesCapillary::set_angle(p, theta);
      FtmodesCapillary::Bridge0 b;
      FtmodesCapillary::characterise(p, b);
      return b.ok ? b.D_rup / (p.R1 + p.R2) : 0.0;
    }

    // attractive force F along the line of centres (en points from j to i)
    inline void apply(const double * en, const double F, ForceData & i_forces, ForceData & j_forces)
    {
      const double fx = -F * en[0], fy = -F * en[1], fz = -F * en[2];
      i_forces.delta_F[0] += fx; i_forces.delta_F[1] += fy; i_forces.delta_F[2] += fz;
      j_forces.delta_F[0] -= fx; j_forces.delta_F[1] -= fy; j_forces.delta_F[2] -= fz;
    }

    // this pass's volume V and virial F r of a bridge not in the account
    inline void accumulate(const SurfacesCloseData & d, const double V, const double virial)
    {
      if (!d.computeflag) return;      // compute pair/gran/local re-evaluates forces: count once
      double * const acc = acc_ptr_;
      if (d.i < nacc_) { acc[ACC * d.i] += 0.5 * V; acc[ACC * d.i + 1] += 1.0; acc[ACC * d.i + 2] += 0.5 * virial; }
      if (d.j < nacc_) { acc[ACC * d.j] += 0.5 * V; acc[ACC * d.j + 1] += 1.0; acc[ACC * d.j + 2] += 0.5 * virial; }
    }

    const char *law_;                                                 // the model's name
    std::string caller_;                                              // "cohesion model <name>" (messages)
    double suction_, tension_;
    double *contactAngle_;
    bool form_initial_, use_table_, first_pass_done_, is_wall_;
    FixPropertyAtom *fix_volume_, *fix_count_, *fix_virial_;
    int history_offset_;
    double required_cdf_;
    int ntypes_;
    int generation_, nkeys_;
    // state the constants and tables were built for
    double built_suction_ = -1.0, built_tension_ = -1.0, table_rmin_ = 0.0, table_rmax_ = 0.0;
    bool built_use_table_ = true;
    std::vector<double> angles_, theta_pair_, cth_pair_, sth_pair_;   // per type pair: ti * (ntypes + 1) + tj
    std::vector<int> angle_of_pair_;
    std::vector<Table> tables_;                                       // one per distinct contact angle
    std::vector<double> key_base_;                                    // per type pair (see H_KEY)
    bool single_angle_ = true;                                        // one contact angle for all pairs:
    double key_base_single_ = 0.0;                                    //   its key base
    static const int ACC = 3;                                         // acc_ values per atom
    std::vector<double> acc_;                                         // per local atom: volume, count, virial
    double *acc_ptr_ = NULL;
    int nacc_ = 0;
    int history_stride_ = 0;
    FixPropertyAtom *fix_account_ = NULL;                             // per atom: half volume, count in contact
    FixPropertyAtom *fix_account_virial_ = NULL;                      // per atom: half virial in contact
    bool resync_ = true;                                              // this pass rebuilds the account
    double contact_offset_ = NU + 1;                                  // key offset of the contact state (see beginPass)
  };

}
}

#endif // COHESION_MODEL_CAPILLARY_TOROIDAL_H_
#endif
