"""Two-segment arm kinematics: where the elbow is, given the hand, the segment lengths and the
swivel angle of the elbow about the shoulder-hand line."""

from __future__ import annotations

import math

import numpy as np

from human_prior._validation import as_finite, as_vectors, cross, positive_values

DOWN = np.array([0.0, 0.0, -1.0])


def elbow_position(
    hand: np.ndarray,
    upper_arm: float | np.ndarray,
    forearm: float | np.ndarray,
    swivel: np.ndarray,
) -> np.ndarray:
    """Elbow position (shoulder at the origin) for hand positions ``(..., 3)``.

    ``swivel`` (rad, ``(...)``) rotates the elbow about the shoulder-hand line, starting from the
    lowest elbow (0 = elbow straight down; positive swings it towards ``down x l``, outwards, to
    the right, for a right arm reaching forwards in a frame with x forwards and z up).
    ``forearm`` is the elbow-to-grip length. The lengths (m) are numbers or arrays that broadcast
    against ``hand``'s leading dimensions (one arm per demonstration of a batch).
    """
    hand = as_vectors("hand", hand)
    upper_arm = positive_values("upper_arm", upper_arm)
    forearm = positive_values("forearm", forearm)
    swivel = as_finite("swivel", swivel)
    reach = np.linalg.norm(hand, axis=-1)
    longest, shortest = upper_arm + forearm, np.abs(upper_arm - forearm)
    outside = (reach >= longest) | (reach <= shortest)
    if np.any(outside):
        index = np.unravel_index(np.argmax(outside), outside.shape)
        bad = np.broadcast_to(reach, outside.shape)[index]
        low = np.broadcast_to(shortest, outside.shape)[index]
        high = np.broadcast_to(longest, outside.shape)[index]
        raise ValueError(
            f"hand is out of reach: distance {bad:.3f} m must lie strictly between "
            f"{low:.3f} and {high:.3f} m"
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


def rotation_matrix(x: float, y: float, z: float) -> np.ndarray:
    """Rodrigues' formula for the rotation vector ``(x, y, z)`` (rad), written on scalars so that
    ``envs.kernels`` compiles this very function for the control loop. numba's on-disk cache of
    the kernels that call it does not see an edit here: delete ``envs/__pycache__`` after one
    (``tests/test_kernels.py`` compares the compiled callers with this function)."""
    angle = math.sqrt(x * x + y * y + z * z)
    R = np.eye(3)
    if angle < 1e-12:
        return R
    x, y, z = x / angle, y / angle, z / angle
    s, c = math.sin(angle), math.cos(angle)
    t = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + t * x * x, t * x * y - s * z, t * x * z + s * y
    R[1, 0], R[1, 1], R[1, 2] = t * x * y + s * z, c + t * y * y, t * y * z - s * x
    R[2, 0], R[2, 1], R[2, 2] = t * x * z - s * y, t * y * z + s * x, c + t * z * z
    return R
