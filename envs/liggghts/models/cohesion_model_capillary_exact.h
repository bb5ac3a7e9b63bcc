/* ----------------------------------------------------------------------
   ftmodes: constant-suction capillary bridge, exact axisymmetric Young-Laplace meniscus (pendular state).

   variable capillaryExactTable string FILE          # the table (ftmodes.capillary.exact_table)
   variable capillaryExactTableKey string KEY        # its checksum: a changed table stops the run
   pair_style gran model hertz tangential history cohesion capillary/exact [form_initial_bridges on|off]

   The same model as capillary/toroidal (cohesion_model_capillary_toroidal.h: bridge lifecycle and
   hysteresis, contact history, per-atom outputs capillaryVolume / capillaryBridges / capillaryVirial,
   properties matricSuction, surfaceTension, contactAngle, dry walls) with the exact bridge instead of the
   toroidal one. The exact bridge has no closed form: its force, water volume and rupture distance come
   from a table solved by the project's Young-Laplace solver (ftmodes.capillary.young_laplace) for the run's
   suction, surface tension and contact angle over the run's radius range (capillary_exact_table.h), and
   interpolated like the toroidal model's own table (4-point Lagrange in ln R1, ln R2 and
   v = sqrt(1 - (r^2 - R^2)/(r_rup^2 - R^2))). D_rup per bridge is interpolated from the nodes' D_rup.
   The table must have been solved for the properties of the run (checked to 1e-12 relative), one contact
   angle for all types, and cover every radius present.
   See envs/liggghts/README.md.
------------------------------------------------------------------------- */

#ifdef COHESION_MODEL
COHESION_MODEL(COHESION_CAPILLARY_EXACT,capillary/exact,11)
#else

#ifndef COHESION_MODEL_CAPILLARY_EXACT_H_
#define COHESION_MODEL_CAPILLARY_EXACT_H_

#include "cohesion_model_capillary_toroidal.h"
#include "capillary_exact_table.h"
#include "input.h"
#include "variable.h"
#include <string>

namespace LIGGGHTS {
namespace ContactModels {

  template<>
  class CohesionModel<COHESION_CAPILLARY_EXACT> : public CohesionModel<COHESION_CAPILLARY_TOROIDAL> {

    typedef CohesionModel<COHESION_CAPILLARY_TOROIDAL> Law;

  public:
    CohesionModel(LAMMPS * lmp, IContactHistorySetup * hsetup, class ContactModelBase * cmb) :
      Law(lmp, hsetup, cmb, "capillary/exact")
    {
      // the contact history has the toroidal model's layout and names: the keys of this law's bridges start
      // at another generation, so that toroidal bridges of a restart are recomputed, never used as exact ones
      generation_ = 1 << 20;
    }

    void registerSettings(Settings & settings)
    {
      // on: at the first force evaluation after this pair_style, every pair within D_rup gets a bridge
      settings.registerOnOff("form_initial_bridges", form_initial_, true);
      // (always tabulated: there is no exact solution in C++ to fall back on)
    }

  protected:
    // the neighbor lists must reach the largest D_rup / (R1 + R2) of the table (read here: it is first
    // needed here, after the properties are connected)
    virtual double max_rupture_ratio(const double rmin, const double rmax, const double,
                                     const std::vector<double> & angles)
    {
      load_table(rmin, rmax, angles);
      return file_.table.max_rupture_ratio();
    }

    virtual bool law_unchanged(const double, const double)
    {
      return built_key_ == file_.key;
    }

    virtual void build_tables(const double, const double)
    {
      for (size_t a = 0; a < tables_.size(); ++a) tables_[a] = file_.table;
      table_rmin_ = file_.table.rmin(); table_rmax_ = file_.table.rmax();
      built_key_ = file_.key;
      char msg[500];
      snprintf(msg, sizeof msg, "capillary/exact: table %s (key %s) for S = %g Pa, T = %g N/m, contact angle %g deg: "
               "%d x %d radius nodes over %g..%g m, %d v intervals, %.1f MB; largest D_rup/(R1+R2) %.5g\n",
               path_.c_str(), file_.key.c_str(), file_.suction, file_.tension, file_.angle_deg, file_.table.nr(),
               file_.table.nr(), file_.table.rmin(), file_.table.rmax(), file_.table.nu(), file_.table.bytes() / 1e6,
               file_.table.max_rupture_ratio());
      if (comm->me == 0) {
        if (screen) fputs(msg, screen);
        if (logfile) fputs(msg, logfile);
      }
    }

    // A new bridge: D_rup and the cubics from the table (a radius outside it is an error: no fallback).
    virtual bool form(double * h, const SurfacesCloseData & d, const int tp, const double gap)
    {
      FtmodesCapillary::Params p;
      make_params(d, tp, p);
      FtmodesCapillary::Table::Stencil st;
      if (tables_.empty() || !tables_[angle_of_pair_[tp]].stencil(p.R1, p.R2, st)) {
        char msg[300];
        snprintf(msg, sizeof msg, "%s: radii %g and %g m are outside the table's %g..%g m (make the table for the "
                 "run's radius range)", caller_.c_str(), p.R1, p.R2, file_.table.rmin(), file_.table.rmax());
        error->one(FLERR, msg);
      }
      const FtmodesCapillary::Table & tab = tables_[angle_of_pair_[tp]];
      double unused, D_rup;
      tab.fold_guess(st, unused, D_rup);
      if (!start_bridge(h, d, p, gap, D_rup)) return false;
      cache_interval(h, d, tp, tab, st);
      return true;
    }

  private:
    void fail(const std::string & why)
    {
      error->all(FLERR, (caller_ + ": " + why).c_str());
    }

    // Reads the table the input names (once per path and key) and checks it against this run.
    void load_table(const double rmin, const double rmax, const std::vector<double> & angles)
    {
      char name[] = "capillaryExactTable", key_name[] = "capillaryExactTableKey";
      const char * path = input->variable->retrieve(name);
      const char * key = input->variable->retrieve(key_name);
      if (!path || !key)
        fail("needs 'variable capillaryExactTable string FILE' and 'variable capillaryExactTableKey string KEY' "
             "before the pair_style (the table of ftmodes.capillary.exact_table and its checksum)");
      if (path_ != path || key_ != key) {
        std::string why;
        FtmodesCapillary::ExactTableFile file;
        if (!FtmodesCapillary::read_exact_table(path, file, why)) fail(std::string("table ") + path + ": " + why);
        if (file.key != key)
          fail(std::string("table ") + path + " has key " + file.key + " but the input names " + key +
               " (the table changed after the input was written)");
        if (file.table.nu() != NU) fail(std::string("table ") + path + ": needs 128 v intervals");
        file_ = file;
        path_ = path; key_ = key;
      }
      char msg[400];
      const double tol = 1e-12;
      if (fabs(file_.suction - suction_) > tol * std::max(fabs(suction_), 1.0)) {
        snprintf(msg, sizeof msg, "table %s was solved for matricSuction %.10g Pa, the run has %.10g", path_.c_str(),
                 file_.suction, suction_);
        fail(msg);
      }
      if (fabs(file_.tension - tension_) > tol * tension_) {
        snprintf(msg, sizeof msg, "table %s was solved for surfaceTension %.10g N/m, the run has %.10g", path_.c_str(),
                 file_.tension, tension_);
        fail(msg);
      }
      for (size_t a = 0; a < angles.size(); ++a)
        if (fabs(angles[a] - file_.angle_deg * M_PI / 180.0) > 1e-9) {
          snprintf(msg, sizeof msg, "table %s was solved for contactAngle %.10g deg, a type pair of the run has %.10g",
                   path_.c_str(), file_.angle_deg, angles[a] * 180.0 / M_PI);
          fail(msg);
        }
      if (rmax > 0.0 && (rmin < file_.table.rmin() || rmax > file_.table.rmax())) {
        snprintf(msg, sizeof msg, "table %s covers radii %g..%g m, the run has %g..%g", path_.c_str(),
                 file_.table.rmin(), file_.table.rmax(), rmin, rmax);
        fail(msg);
      }
    }

    FtmodesCapillary::ExactTableFile file_;
    std::string path_, key_;            // the table read into file_ (path and the key the input named)
    std::string built_key_;             // the key of the table in tables_
  };

}
}

#endif // COHESION_MODEL_CAPILLARY_EXACT_H_
#endif
