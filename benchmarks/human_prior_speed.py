"""Speed of human_prior: batched stiffness matrices per second and identification time, each next
to a naive per-sample loop with scipy.linalg.logm, measured side by side in one run.

    python benchmarks/human_prior_speed.py
    python benchmarks/human_prior_speed.py --configurations 100000 --naive-samples 200
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings

import numpy as np
import scipy.linalg
from scipy.optimize import minimize

from human_prior import SUBJECTS, endpoint_stiffness, identify
from human_prior.cohort import synthetic_subject
from human_prior.kinematics import elbow_position


def naive_stiffness(l, r, p, params):
    """Per sample, straight from equations (1)-(10)."""
    n = np.cross(r, l)
    m = np.cross(n, l)
    V = np.column_stack((l / np.linalg.norm(l), m / np.linalg.norm(m), n / np.linalg.norm(n)))
    d1, d2 = np.linalg.norm(l), np.linalg.norm(n) / np.linalg.norm(l)
    a = params.c1 * p + params.c2
    return V @ np.diag([a, a * params.alpha1 / d1, a * params.alpha2 * d2]) @ V.T


def naive_identify(l, r, p, K_measured):
    """Equation (12) with a per-sample logm in the objective and finite-difference gradients."""
    logs = [scipy.linalg.logm(K).real for K in K_measured]

    def cost(theta):
        from human_prior import ArmModelParams

        params = ArmModelParams(*theta)
        return sum(
            np.linalg.norm(
                scipy.linalg.logm(naive_stiffness(l[i], r[i], p[i], params)).real - logs[i]
            )
            for i in range(len(l))
        )

    bounds = [(0.0, 2e4), (1.0, 5e3), (1e-3, 5.0), (1e-3, 50.0)]
    return minimize(cost, [1000.0, 100.0, 0.25, 2.5], method="L-BFGS-B", bounds=bounds).x


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--configurations", type=int, default=1_000_000, help="arm configurations, batched"
    )
    parser.add_argument(
        "--naive-samples", type=int, default=2000, help="configurations of the naive loop"
    )
    parser.add_argument(
        "--naive-identification",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also time the naive identification (about a minute and a half)",
    )
    args = parser.parse_args(argv)
    if min(args.configurations, args.naive_samples) < 1:
        parser.error("--configurations and --naive-samples must be positive")
    warnings.filterwarnings("ignore", message="logm result may be inaccurate")
    rng = np.random.default_rng(0)
    n = args.configurations
    hands = rng.uniform([0.2, -0.25, -0.3], [0.4, 0.05, 0.0], size=(n, 3))  # within reach
    elbows = elbow_position(hands, 0.30, 0.34, rng.uniform(-1.0, 0.0, n))
    p = rng.uniform(0.0, 1.0, n)
    params = SUBJECTS["AVG"]
    endpoint_stiffness(hands[:1000], elbows[:1000], p[:1000], params)  # warm-up
    start = time.perf_counter()
    endpoint_stiffness(hands, elbows, p, params)
    batched_rate = n / (time.perf_counter() - start)
    m = min(args.naive_samples, n)
    start = time.perf_counter()
    for i in range(m):
        scipy.linalg.logm(naive_stiffness(hands[i], elbows[i], p[i], params))
    naive_rate = m / (time.perf_counter() - start)
    print(f"endpoint_stiffness, batched over {n:,} configurations: {batched_rate:,.0f} matrices/s")
    print(f"naive per-sample loop with logm ({m} samples):        {naive_rate:,.0f} matrices/s")
    print(f"ratio: {batched_rate / naive_rate:,.0f}x")

    data = synthetic_subject("A", np.random.default_rng(1))
    sample = (data.l[0], data.r[0], data.p[0], data.K_measured[0])
    identify(*sample)  # warm-up
    start = time.perf_counter()
    result = identify(*sample)
    fast = time.perf_counter() - start
    print(f"identify (42 samples, 8 starts):      {fast * 1000:.1f} ms  -> {result.params}")
    if not args.naive_identification:
        return 0
    start = time.perf_counter()
    naive_theta = naive_identify(*sample)
    slow = time.perf_counter() - start
    print(
        f"naive identification (logm, 1 start): {slow * 1000:.1f} ms  -> {np.round(naive_theta, 3)}"
    )
    print(f"ratio: {slow / fast:,.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
