// Accuracy of the capillary/toroidal table (envs/liggghts/models/capillary_toroidal_geometry.h) against the
// exact toroidal solution of the same header, at random radii and table variables, the way the LIGGGHTS
// model uses it (D_rup exact per bridge; force = G r, r = R1 + R2 + gap).
//
//   capillary_table_check S_Pa theta_deg rmin_m rmax_m nsamples
//
// prints one line: "nr NR bytes B maxF E maxV E fold E contact E selfF E selfV E" (relative errors).
#include "capillary_toroidal_geometry.h"
#include <cstdio>
#include <cstdlib>
#include <random>

using namespace FtmodesCapillary;

int main(int argc, char **argv)
{
  if (argc != 6) { fprintf(stderr, "usage: %s S theta_deg rmin rmax nsamples\n", argv[0]); return 2; }
  const double S = atof(argv[1]), theta = atof(argv[2]) * M_PI / 180.0, rmin = atof(argv[3]), rmax = atof(argv[4]);
  const int nsamples = atoi(argv[5]);
  // the model's settings (cohesion_model_capillary_toroidal.h)
  const double dlr = 0.0125;
  const int nu = 128, nr_max = 64;
  Params p0;
  p0.S = S; p0.T = 0.073;
  set_angle(p0, theta);
  Table tab;
  if (!tab.build(p0, rmin, rmax, dlr, nu, nr_max)) { printf("build failed\n"); return 1; }
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  double errF = 0, errV = 0, errFold = 0, errContact = 0;
  for (int k = 0; k < nsamples; ++k) {
    Params p = p0;
    const double Ra = rmin + (rmax - rmin) * uni(rng);
    const double Rb = (k % 8 == 0) ? Ra : rmin + (rmax - rmin) * uni(rng);   // some equal pairs
    set_radii(p, Ra, Rb);
    Bridge0 b;
    characterise(p, b);
    if (!b.ok) { printf("characterise failed\n"); return 1; }
    const double R = p.R1 + p.R2;
    for (int m = 0; m < 12; ++m) {
      // v = 0 (rupture), v = 1 (contact), v near the fold, elsewhere uniform; the exact Newton solve is
      // limited by round-off within ~1e-6 D_rup of the fold, so the fold itself is checked at v = 0
      const double v = (m == 0) ? 0.0 : (m == 1) ? 1.0 : (m == 2) ? 1e-3 + 1e-2 * uni(rng) : uni(rng);
      Shape s;
      double phi, gap;
      if (m == 0) { phi = b.phi_fold; gap = b.D_rup; eval(p, phi, s, false); }
      else if (m == 1) { phi = b.phi_0; gap = 0.0; eval(p, phi, s, false); }
      else {
        gap = gap_at(R, b.D_rup, v);
        if (!solve_stable(p, b.phi_fold, b.phi_0, 0.5 * (b.phi_fold + b.phi_0), gap, b.phi_fold, 0.0, phi, s)) {
          printf("solve failed\n");
          return 1;
        }
      }
      const double F = force(p, s.r_int), V = volume(p, phi, s);
      double G, Vt;
      if (!tab.value(p.R1, p.R2, v, G, Vt)) { printf("radii outside the table\n"); return 1; }
      const double eF = fabs(G * (R + gap) / F - 1.0), eV = fabs(Vt / V - 1.0);
      errF = std::max(errF, eF);
      errV = std::max(errV, eV);
      if (m == 0) errFold = std::max(errFold, std::max(eF, eV));
      if (m == 1) errContact = std::max(errContact, std::max(eF, eV));
    }
  }
  double selfF, selfV;
  tab.self_check(p0, selfF, selfV);
  printf("nr %d bytes %zu maxF %.3e maxV %.3e fold %.3e contact %.3e selfF %.3e selfV %.3e\n", tab.nr(), tab.bytes(),
         errF, errV, errFold, errContact, selfF, selfV);
  return 0;
}
