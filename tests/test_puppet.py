import numpy as np
import pytest

from naturalness_addon import puppet


def test_capsule_spans_the_bone_and_is_closed():
    v, f = puppet.capsule(0.4, 0.05, 0.03, segments=10, rings=3)
    assert v[:, 1].min() == pytest.approx(-0.05) and v[:, 1].max() == pytest.approx(0.43)
    radial = np.hypot(v[:, 0], v[:, 2])
    assert radial.max() == pytest.approx(0.05)
    assert min(map(min, f)) >= 0 and max(map(max, f)) < len(v)
    # every edge is shared by exactly two quads: a closed surface
    edges = {}
    for quad in f:
        for a, b in zip(quad, quad[1:] + quad[:1]):
            key = (min(a, b), max(a, b))
            edges[key] = edges.get(key, 0) + 1
    assert set(edges.values()) == {2}
    # outward winding: the signed volume is positive
    vol = sum(np.dot(v[q[0]], np.cross(v[q[k]], v[q[k + 1]])) for q in f for k in range(1, len(q) - 1)) / 6
    assert vol > 0


def test_capsule_rejects_bad_sizes():
    with pytest.raises(ValueError, match="expected length"):
        puppet.capsule(-1.0, 0.1)
