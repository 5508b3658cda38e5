"""Replay the paper's protocol on the synthetic cohort and identify each subject: the true and the
recovered parameters, and E_K (equation 13) on the evaluation repetition, next to Table 1.

    python scripts/identify_cohort.py --seed 0
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from human_prior import PAPER_MODEL_ERROR, SUBJECTS, endpoint_stiffness, identify
from human_prior.cohort import synthetic_subject
from human_prior.metrics import compare_stiffness


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(
        "| subject | c1 true / fit | c2 true / fit | alpha1 true / fit | alpha2 true / fit | "
        "E_K eval (ours) | E_K paper | max rel. error, noise-free fit | fit time |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for subject in "ABCD":
        data = synthetic_subject(subject, rng)
        start = time.perf_counter()
        result = identify(data.l[0], data.r[0], data.p[0], data.K_measured[0])
        elapsed = time.perf_counter() - start
        K_eval = endpoint_stiffness(data.l[1], data.r[1], data.p[1], result.params)
        error = compare_stiffness(K_eval, data.K_measured[1]).model_error
        exact = identify(data.l[0], data.r[0], data.p[0], data.K_true[0]).params
        truth = SUBJECTS[subject]
        relative = np.max(np.abs(exact.as_array() / truth.as_array() - 1))
        cells = [
            f"{getattr(truth, k):.3f} / {getattr(result.params, k):.3f}"
            for k in ("c1", "c2", "alpha1", "alpha2")
        ]
        print(
            f"| {subject} | " + " | ".join(cells) + f" | {100 * error:.2f}% | "
            f"{100 * PAPER_MODEL_ERROR[subject]:.2f}% | {relative:.1e} | {elapsed * 1000:.0f} ms |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
