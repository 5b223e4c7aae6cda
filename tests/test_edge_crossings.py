"""`edges.crossings` on profiles whose mid-level crossings are known in closed form.

The profiles are linear within 1 px of each crossing and sampled every 0.25 px, so
linear interpolation between samples is exact there: the expected offsets hold to
rounding (1e-12 px).
"""

import numpy as np

from capsule_elastometry.contour.edges import crossings

OFFSETS = np.arange(-6.0, 6.0 + 0.125, 0.25)
LOW, HIGH = 0.2, 1.0


def ramp(centre, rising=True, low=LOW, high=HIGH):
    """From ``low`` to ``high`` (``rising``, else back), linearly over centre - 1 to centre + 1."""
    t = np.clip((OFFSETS - centre + 1.0) / 2.0, 0.0, 1.0)
    return low + (high - low) * (t if rising else 1.0 - t)


def test_rising_and_falling_steps_cross_at_their_centres():
    centres = np.array([-2.3, -0.6, 0.0, 0.37, 1.9])
    for rising in (True, False):
        profiles = np.array([ramp(c, rising) for c in centres])
        np.testing.assert_allclose(crossings(profiles, OFFSETS, -5.0, 5.0), centres, atol=1e-12)


def test_the_upward_crossing_nearest_to_zero_is_taken_within_the_search():
    # up through the mid level at -3, down at -1, up again at +2
    profile = np.where(OFFSETS < -0.5, np.minimum(ramp(-3.0), ramp(-1.0, rising=False)), ramp(2.0))[None, :]
    np.testing.assert_allclose(crossings(profile, OFFSETS, -5.0, 5.0), [2.0], atol=1e-12)
    np.testing.assert_allclose(crossings(profile, OFFSETS, -5.0, 5.0, search=(-5.0, 0.0)), [-3.0], atol=1e-12)


def test_no_crossing_and_weak_steps_are_nan():
    flat = np.full((1, OFFSETS.size), 0.7)
    weak = ramp(0.5, low=0.69, high=0.71)[None, :]  # a step of 0.02, below the 0.03 that counts
    outside = ramp(3.0)[None, :]
    assert np.isnan(crossings(flat, OFFSETS, -5.0, 5.0)[0])
    assert np.isnan(crossings(weak, OFFSETS, -5.0, 5.0)[0])
    assert np.isnan(crossings(outside, OFFSETS, -5.0, 5.0, search=(-5.0, 1.0))[0])


def test_the_lazy_search_along_normals_gives_the_full_search_bit_for_bit():
    # edges._locate samples only the offsets the search reads (crossings_on_normals); the reference is every
    # offset sampled (sample_profiles) and searched (crossings). A noisy disk gives rows with several
    # crossings either side of 0, rows with none (weak or flat) and normals in every direction.
    from types import SimpleNamespace

    from capsule_elastometry.contour.edges import _locate, sample_profiles
    from capsule_elastometry.contour.spline_sampling import spline_coefficients

    rng = np.random.default_rng(7)
    rows, columns = np.mgrid[0:120, 0:140]
    image = np.where(np.hypot(columns - 70.3, rows - 58.6) < 40.0, 0.3, 1.0) + rng.normal(0.0, 0.12, rows.shape)
    image[:, 120:] = 0.3  # a flat region: no crossing there
    angle = rng.uniform(0.0, 2.0 * np.pi, 3000)
    radius = 40.0 + rng.uniform(-4.0, 4.0, angle.size)
    x, y = 70.3 + radius * np.cos(angle), 58.6 + radius * np.sin(angle)
    x[:200], y[:200] = rng.uniform(122.0, 136.0, 200), rng.uniform(10.0, 110.0, 200)
    offsets = np.arange(-4.2, 4.2 + 0.1, 0.2)
    coefficients, origin = spline_coefficients(image), (0, 0)
    model = SimpleNamespace(locate="crossing")
    for inside, outside in ((-3.2, 3.2), (-1.0, 2.4)):
        expected = crossings(sample_profiles(coefficients, x, y, np.cos(angle), np.sin(angle), offsets, origin),
                             offsets, inside, outside)
        found = _locate(coefficients, x, y, np.cos(angle), np.sin(angle), offsets, origin, inside, outside, model)
        assert np.isfinite(expected).sum() > 2000 and np.isnan(expected).sum() > 200
        np.testing.assert_array_equal(found, expected)
