"""Accuracy and speed of the toroidal capillary reference (ftmodes.capillary.toroidal).

Accuracy: the same closed-form reduction re-solved in extended precision (np.longdouble, eps ~1e-19 on
x86-64) by bisection on D(phi) = gap; the float64 results are compared with it across gaps from contact
to the rupture fold. Speed: bridge_force on 10^4 gaps.

    .venv/bin/python bench/bench_capillary_reference.py
"""

import time

import numpy as np

from ftmodes.capillary import toroidal

T = 0.073
R = 1e-5


def extended_force(r1, r2, gap, suction, theta):
    ld = np.longdouble
    r_small, r_large = sorted((ld(r1), ld(r2)))
    k, th = ld(suction) / ld(T), ld(theta)
    phi_fold, gap_fold, phi_neg = toroidal._fold(float(r_small), float(r_large), float(k), float(theta))
    lo, hi = ld(phi_fold), ld(phi_neg)
    target = ld(max(gap, 0.0))
    for _ in range(200):  # bisection on the falling (stable) side
        mid = (lo + hi) / 2
        if mid <= lo or mid >= hi:
            break
        if toroidal._geometry(np.array([mid]), r_small, r_large, k, th)[3][0] >= target:
            lo = mid
        else:
            hi = mid
    r_int = toroidal._geometry(np.array([lo]), r_small, r_large, k, th)[1][0]
    return ld(suction) * np.pi * r_int**2 + 2 * np.pi * ld(T) * r_int


def main():
    if np.finfo(np.longdouble).eps > 1e-18:
        print("np.longdouble is not extended precision on this platform; accuracy check skipped")
    else:
        print("r1/R r2/R  S[kPa] theta  gap/rupture  max|rel err| of force (float64 vs longdouble)")
        for r2, suction, theta in [(R, 20e3, 0.0), (R, 5e3, 0.0), (1.5 * R, 200e3, 0.0), (0.5 * R, 50e3, 0.5),
                                   (R, 1e7, 1.0)]:
            rupture = toroidal.rupture_distance(R, r2, suction, T, theta)
            for fracs in ([0.0, 0.3, 0.6, 0.9], [0.99, 0.9999]):
                errs = []
                for frac in fracs:
                    ref = extended_force(R, r2, frac * rupture, suction, theta)
                    got = toroidal.solve_bridge(R, r2, frac * rupture, suction, T, theta).force
                    errs.append(float(abs(got - ref) / ref))
                print(f"{1:4.1f} {r2 / R:4.1f} {suction / 1e3:7.0f} {theta:5.2f}  {str(fracs):>18}  {max(errs):.2e}")
    gaps = np.linspace(-1e-7, 3e-6, 10_000)
    toroidal._fold.cache_clear()
    t0 = time.perf_counter()
    toroidal.bridge_force(R, 1.1 * R, gaps, 20e3, T)
    print(f"bridge_force on {gaps.size} gaps: {1e3 * (time.perf_counter() - t0):.1f} ms (incl. fold)")
    t0 = time.perf_counter()
    for g in gaps[:1000]:
        toroidal.solve_bridge(R, 1.1 * R, g, 20e3, T)
    print(f"solve_bridge: {1e6 * (time.perf_counter() - t0) / 1000:.0f} us per call (fold cached)")


if __name__ == "__main__":
    main()
