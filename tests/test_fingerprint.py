"""No result moves: the rollouts of every action mode on both robots equal the stored fingerprint
(``tests/fingerprint.py``; written from 4b90b4c, the code of the README's latest studies, whose
compiled log-Euclidean kernel (67c0d67) moved the residual cases' last bits, up to 2e-9 relative,
against the file before it; the comparison's tolerance is 1e-7 relative). The ``v4`` cases, the
default task's (its frictional pairs, their broad phase, the stall and the summed normal force),
were added on 2026-12-24 by ``python -m tests.fingerprint --new``, the others kept bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from tests.fingerprint import CASES, FINGERPRINT, rollout

STORED = np.load(FINGERPRINT)


@pytest.mark.parametrize("case", sorted(CASES))
def test_rollout_equals_the_stored_fingerprint(case):
    now = rollout(**CASES[case])
    stored = {
        key.split(":", 1)[1]: STORED[key] for key in STORED.files if key.startswith(case + ":")
    }
    assert sorted(now) == sorted(stored), "the info keys changed"
    for key, value in now.items():
        # Bit-identical where it was written; the tolerance only admits another CPU's rounding.
        np.testing.assert_allclose(
            value, stored[key], rtol=1e-7, atol=1e-9, err_msg=f"{case}: {key}"
        )


def test_the_fingerprint_tells_every_case_apart():
    """A fingerprint two cases share could not catch a change in one of them: every pair differs
    in its observations or its rewards (prior and scratch only in the prior's penalty)."""
    cases = sorted(CASES)
    for i, first in enumerate(cases):
        for second in cases[i + 1 :]:
            same = [
                np.array_equal(STORED[f"{first}:{key}"], STORED[f"{second}:{key}"])
                for key in ("obs", "reward", "info.reward_prior")
            ]
            assert not all(same), (first, second)


def test_every_action_mode_has_a_fingerprint_case():
    from envs.modes import MODES

    assert set(MODES) <= {kwargs["mode"] for kwargs in CASES.values()}
