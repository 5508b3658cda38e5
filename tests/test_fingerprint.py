"""No result moves: the rollouts of every action mode on both robots equal the stored fingerprint
(``tests/fingerprint.py``, written from the code the README's study ran on)."""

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


def test_the_fingerprint_tells_modes_apart():
    """A fingerprint that every mode shares could not catch a mode's change."""
    obs = [STORED[f"{case}:obs"][5] for case in CASES if case.startswith("floating_peg/")]
    assert len({tuple(np.round(o, 9)) for o in obs}) == len(obs)
