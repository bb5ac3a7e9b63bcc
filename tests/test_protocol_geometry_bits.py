"""The preparation's sizes and solid fractions are the same to the bit on every CPU.

A second radius-expansion pass takes the first pass's jammed solid fraction as its guess, and that guess
(its repr) keys the pass's checkpoints: a pass resumed on another machine must compute the same float, or it
starts again from zero. numpy dispatches ``power`` by CPU (on AVX-512 it uses SVML, which differs from glibc
in the last bit for about a quarter of the values: ``x ** 3`` and ``x ** -0.5`` here), while +, −, ×, ÷
and sqrt are IEEE-rounded everywhere. So each value is checked against a scalar computation in Python
floats and the math module, which gives the same bits on any IEEE machine."""

from __future__ import annotations

import math

import numpy as np

from ftmodes.protocol import geometry

D_MIN, D_MAX = 1.0e-5, 3.0e-5  # the wide PSD at d̄ = 0.02 mm


def test_diameters_are_ieee_scalar_arithmetic():
    drawn = geometry.sample_diameters_uniform_by_weight(np.random.default_rng(7), 4096, D_MIN, D_MAX)
    a, b = D_MIN ** -2, D_MAX ** -2
    scalar = [1.0 / math.sqrt(a - u * (a - b)) for u in np.random.default_rng(7).random(4096).tolist()]
    assert drawn.tolist() == scalar
    assert D_MIN <= min(scalar) and max(scalar) <= D_MAX


def test_solid_volume_is_exactly_rounded():
    d = geometry.sample_diameters_uniform_by_weight(np.random.default_rng(3), 16356, D_MIN, D_MAX)
    cubes = [math.pi / 6 * (x * x * x) for x in d.tolist()]
    assert geometry.solid_volume(d) == math.fsum(cubes)
    # the order of the spheres does not change it (an exactly rounded sum)
    assert geometry.solid_volume(d[::-1]) == geometry.solid_volume(d)


def test_diameters_for_a_solid_volume_stop_where_the_scalar_running_sum_does():
    target = 0.6 * (20 * 2.0e-5) ** 3
    drawn = geometry.diameters_for_solid_volume(np.random.default_rng(1), target, D_MIN, D_MAX)
    rng, total, scalar, done = np.random.default_rng(1), 0.0, [], False
    a, b = D_MIN ** -2, D_MAX ** -2
    while not done:  # chunks of 1024 as diameters_for_solid_volume draws them: a running sum per chunk
        partial = 0.0
        for u in rng.random(1024).tolist():
            x = 1.0 / math.sqrt(a - u * (a - b))
            scalar.append(x)
            partial += math.pi / 6 * (x * x * x)
            if partial + total >= target:
                done = True
                break
        total += partial
    assert len(scalar) > 1024 and drawn.tolist() == scalar
