// The capillary/exact model's table lookup, on its own: reads a table file (capillary_exact_table.h, as the
// LIGGGHTS model does) and prints, for each "R1 R2 v" line on stdin, the force F = G r, the water volume
// and the rupture distance the model would use (tests/test_capillary_exact.py compares them with the
// Python Young-Laplace solver).
#include "capillary_exact_table.h"
#include <cstdio>

int main(int argc, char **argv)
{
  if (argc != 2) { fprintf(stderr, "usage: %s TABLE < 'R1 R2 v' lines\n", argv[0]); return 2; }
  FtmodesCapillary::ExactTableFile file;
  std::string why;
  if (!FtmodesCapillary::read_exact_table(argv[1], file, why)) { fprintf(stderr, "table: %s\n", why.c_str()); return 1; }
  printf("key %s nr %d nu %d ratio %.17g\n", file.key.c_str(), file.table.nr(), file.table.nu(),
         file.table.max_rupture_ratio());
  double R1, R2, v;
  while (scanf("%lf %lf %lf", &R1, &R2, &v) == 3) {
    FtmodesCapillary::Table::Stencil st;
    if (!file.table.stencil(R1, R2, st)) { printf("outside\n"); continue; }
    double phi, drup, G, V;
    file.table.fold_guess(st, phi, drup);
    file.table.value(R1, R2, v, G, V);
    const double R = R1 + R2, r = R + FtmodesCapillary::gap_at(R, drup, v);
    printf("%.17g %.17g %.17g\n", G * r, V, drup);
  }
  return 0;
}
