/* ----------------------------------------------------------------------
   ftmodes: the table file of the capillary/exact cohesion model.

   Pure C++ (no LIGGGHTS types): included by cohesion_model_capillary_exact.h and by the standalone check
   tests/capillary_exact_check.cpp. The file is written by the project's Young-Laplace solver
   (ftmodes.capillary.exact_table, where its layout is described): a text header (format, suction_pa,
   surface_tension_n_per_m, contact_angle_deg, the grid, checksum) and after a line "data" per radius node
   pair D_rup, H_0..H_nu, V_0..V_nu. The checksum is FNV-1a (64 bit) of the data bytes; read() recomputes it,
   so an edited or truncated table is refused.
------------------------------------------------------------------------- */

#ifndef FTMODES_CAPILLARY_EXACT_TABLE_H_
#define FTMODES_CAPILLARY_EXACT_TABLE_H_

#include "capillary_toroidal_geometry.h"
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace FtmodesCapillary {

  struct ExactTableFile {
    double suction, tension, angle_deg;   // what the table was solved for
    std::string key;                      // checksum of the data (16 hex digits)
    Table table;
  };

  inline std::string fnv1a64(const char *data, const size_t n)
  {
    unsigned long long h = 0xcbf29ce484222325ULL;
    for (size_t k = 0; k < n; ++k) { h ^= (unsigned char)data[k]; h *= 0x100000001b3ULL; }
    char out[17];
    snprintf(out, sizeof out, "%016llx", h);
    return out;
  }

  // Reads and checks `path`. On failure returns false with the reason in `why`.
  inline bool read_exact_table(const char *path, ExactTableFile &out, std::string &why)
  {
    FILE *f = fopen(path, "rb");
    if (!f) { why = std::string("cannot open '") + path + "'"; return false; }
    std::string raw;
    char buf[1 << 16];
    size_t got;
    while ((got = fread(buf, 1, sizeof buf, f)) > 0) raw.append(buf, got);
    fclose(f);
    const char *format = "ftmodes-capillary-exact-table 1\n";
    if (raw.compare(0, strlen(format), format) != 0) { why = "not a capillary/exact table (format line)"; return false; }
    const size_t mark = raw.find("\ndata\n");
    if (mark == std::string::npos) { why = "no 'data' line"; return false; }
    const size_t start = mark + 6;
    const std::string head = raw.substr(0, mark + 1);
    double lr0 = 0.0, dlr = 0.0;
    int nr = 0, nu = 0, seen = 0;
    char checksum[64] = "";
    size_t pos = head.find('\n') + 1;
    while (pos < head.size()) {
      const size_t end = head.find('\n', pos);
      const std::string line = head.substr(pos, end - pos);
      pos = end + 1;
      char name[64];
      char value[64];
      if (sscanf(line.c_str(), "%63s %63s", name, value) != 2) continue;
      const std::string n(name);
      if (n == "suction_pa") { out.suction = strtod(value, NULL); seen |= 1; }
      else if (n == "surface_tension_n_per_m") { out.tension = strtod(value, NULL); seen |= 2; }
      else if (n == "contact_angle_deg") { out.angle_deg = strtod(value, NULL); seen |= 4; }
      else if (n == "ln_radius_0") { lr0 = strtod(value, NULL); seen |= 8; }
      else if (n == "ln_radius_step") { dlr = strtod(value, NULL); seen |= 16; }
      else if (n == "radius_nodes") { nr = atoi(value); seen |= 32; }
      else if (n == "v_intervals") { nu = atoi(value); seen |= 64; }
      else if (n == "checksum") { snprintf(checksum, sizeof checksum, "%s", value); seen |= 128; }
    }
    if (seen != 255) { why = "header incomplete"; return false; }
    out.key = fnv1a64(raw.data() + start, raw.size() - start);
    if (out.key != checksum) {
      why = "checksum " + out.key + " of the data differs from the header's " + checksum + " (table edited or truncated)";
      return false;
    }
    const size_t nodes = (size_t)nr * nr, per = 1 + 2 * (size_t)(nu + 1);
    std::vector<double> drup(nodes), H(nodes * (nu + 1)), V(nodes * (nu + 1));
    const char *p = raw.c_str() + start;
    for (size_t node = 0; node < nodes; ++node)
      for (size_t k = 0; k < per; ++k) {
        char *e;
        const double x = strtod(p, &e);
        if (e == p) { why = "data shorter than the header's grid"; return false; }
        p = e;
        if (k == 0) drup[node] = x;
        else if (k <= (size_t)nu + 1) H[node * (nu + 1) + k - 1] = x;
        else V[node * (nu + 1) + k - nu - 2] = x;
      }
    if (!out.table.load(lr0, dlr, nr, nu, drup, H, V)) { why = "grid or node values invalid"; return false; }
    return true;
  }

}

#endif
