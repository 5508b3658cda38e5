"""Two-segment arm kinematics: where the elbow is, given the hand, the segment lengths and the
swivel angle of the elbow about the shoulder-hand line."""

from __future__ import annotations

import numpy as np

from human_prior._validation import as_finite, as_vectors, cross, positive_scalar

DOWN = np.array([0.0, 0.0, -1.0])


def elbow_position(
    hand: np.ndarray, upper_arm: float, forearm: float, swivel: np.ndarray
) -> np.ndarray:
    """Elbow position (shoulder at the origin) for hand positions ``(..., 3)``.

    ``swivel`` (rad, ``(...)``) rotates the elbow about the shoulder-hand line, starting from the
    lowest elbow (0 = elbow straight down; positive swings it towards ``down x l``, outwards, to
    the right, for a right arm reaching forwards in a frame with x forwards and z up).
    ``forearm`` is the elbow-to-grip length.
    """
    hand = as_vectors("hand", hand)
    upper_arm = positive_scalar("upper_arm", upper_arm)
    forearm = positive_scalar("forearm", forearm)
    swivel = as_finite("swivel", swivel)
    reach = np.linalg.norm(hand, axis=-1)
    if reach.size and (
        reach.max() >= upper_arm + forearm or reach.min() <= abs(upper_arm - forearm)
    ):
        raise ValueError(
            f"hand is out of reach: distance {reach.max():.3f} m must lie strictly between "
            f"{abs(upper_arm - forearm):.3f} and {upper_arm + forearm:.3f} m"
        )
    axis = hand / reach[..., None]
    along = (upper_arm**2 - forearm**2 + reach**2) / (2.0 * reach)
    radius = np.sqrt(upper_arm**2 - along**2)
    down = DOWN - np.einsum("...i,i->...", axis, DOWN)[..., None] * axis
    down_norm = np.linalg.norm(down, axis=-1)
    if down_norm.size and down_norm.min() < 1e-6:
        raise ValueError("hand is straight below the shoulder; the swivel reference is undefined")
    down = down / down_norm[..., None]
    side = cross(down, axis)
    swivel = swivel[..., None]
    return along[..., None] * axis + radius[..., None] * (
        np.cos(swivel) * down + np.sin(swivel) * side
    )
