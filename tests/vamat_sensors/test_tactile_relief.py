"""Micro-relief in the tactile image, against theory: the elastic layer, partial contact, the optics.

The sinusoid tests press a flat gel (no dome) onto a box's flat face, so that the pressure under
it is uniform (force / gel area) and every prediction is a closed form: the gel takes on
A s (2 - s) of a wave (s = pressure / complete-contact pressure of the bonded layer), the
pixel's box footprint passes sinc(k p / 2) of it, and the image changes by the LEDs' gain times
the slope, blurred by the lens.
"""

import cv2
import numpy as np
import pytest
import trimesh
from scipy.integrate import quad
from scipy.linalg import expm

from vamat_sensors.core.gel import GelConfig, pixel_grid, press
from vamat_sensors.core.gel_relief import conformity, full_contact_pressure_pa, layer_compliance_ratio
from vamat_sensors.core.materials import draw_surface
from vamat_sensors.core.scene_object import SurfaceTexture
from vamat_sensors.core.surface_relief import ReliefWaves, footprint, relief_waves
from vamat_sensors.core.tactile import TactileConfig, TactileSensor
from vamat_sensors.core.tactile_shading import ShadingConfig, TactileShader

BOX = trimesh.creation.box((0.10, 0.08, 0.06))  # its top face z = 0.03 is wider than the gel
TOP, DOWN = np.array([0.0, 0.0, 0.03]), np.array([0.0, 0.0, -1.0])
QVGA = GelConfig(width_px=240, height_px=320)
SMOOTH_FINISHES = ("glaze", "polished", "enamel", "smooth")
NO_RELIEF = ReliefWaves(np.zeros((1, 3)), np.zeros(1), 0.0)


def navier_layer_ratio(kh: float, poisson_ratio: float) -> float:
    """Solve Navier's equations for a layer (unit modulus, k = 1) bonded at depth kh, loaded by cos(x).

    u = U(z) sin x, w = W(z) cos x turn the equations into y' = A y for y = (U, W, U', W'); the
    surface carries the pressure without shear, the base does not move. Returns the surface
    displacement over the half-space's, 2 (1 - nu^2).
    """
    mu = 1.0 / (2.0 * (1.0 + poisson_ratio))
    lam = poisson_ratio / ((1.0 + poisson_ratio) * (1.0 - 2.0 * poisson_ratio))
    system = np.zeros((4, 4))
    system[0, 2] = system[1, 3] = 1.0
    system[2, 0], system[2, 3] = (lam + 2.0 * mu) / mu, (lam + mu) / mu
    system[3, 1], system[3, 2] = mu / (lam + 2.0 * mu), -(lam + mu) / (lam + 2.0 * mu)
    at_base = expm(system * kh)
    conditions = np.array([[lam, 0.0, 0.0, lam + 2.0 * mu], [0.0, -mu, mu, 0.0], at_base[0], at_base[1]])
    surface = np.linalg.solve(conditions, [-1.0, 0.0, 0.0, 0.0])
    return float(surface[1] / (2.0 * (1.0 - poisson_ratio**2)))


def westergaard_share(share: float) -> float:
    """Return the fundamental of Westergaard's partial-contact pressure over p*, at mean pressure share p*.

    p(x) = 2 p / s cos(pi x / L) sqrt(s - sin^2(pi x / L)) inside the contact (Johnson, ch. 13).
    """
    half_angle = np.arcsin(np.sqrt(share))

    def pressure(theta: float) -> float:
        return 2.0 * np.cos(theta) * np.sqrt(max(share - np.sin(theta) ** 2, 0.0))  # times p*

    return 2.0 / np.pi * quad(lambda t: pressure(t) * np.cos(2.0 * t), -half_angle, half_angle)[0]


@pytest.mark.parametrize("kh", [0.3, 0.7, 1.5, 3.0, 8.0])
def test_layer_compliance_matches_navier_equations(kh: float) -> None:
    assert layer_compliance_ratio(kh) == pytest.approx(navier_layer_ratio(kh, 0.49999), rel=1e-3)


def test_layer_compliance_limits() -> None:
    assert layer_compliance_ratio(60.0) == pytest.approx(1.0)  # short relief: the half-space
    assert layer_compliance_ratio(1e-3) == pytest.approx(2.0 / 3.0 * 1e-9, rel=1e-3)  # long: stiff
    assert layer_compliance_ratio(0.00999) == pytest.approx(layer_compliance_ratio(0.01001), rel=1e-2)
    assert np.all(np.diff(layer_compliance_ratio(np.geomspace(1e-3, 10.0, 200))) > 0)


@pytest.mark.parametrize("share", [0.05, 0.3, 0.6, 0.9, 1.0])
def test_conformity_is_westergaards_partial_contact(share: float) -> None:
    assert conformity(share * 2e4, 2e4) == pytest.approx(westergaard_share(share), abs=1e-6)


def test_conformity_is_none_without_pressure_and_complete_beyond_p_star() -> None:
    assert conformity(0.0, 5e3) == 0.0
    np.testing.assert_allclose(conformity(np.array([5e3, 1e4, 1e6]), 5e3), 1.0)
    half_space = full_contact_pressure_pa(1e-5, 2 * np.pi / 1e-4, GelConfig(thickness_m=1.0))
    assert half_space == pytest.approx(np.pi * 4.0 / 3.0 * GelConfig().stiffness_pa * 1e-5 / 1e-4)


def test_the_press_reports_the_beds_pressure_where_it_touches() -> None:
    gel = GelConfig(width_px=40, height_px=60)
    heights = np.zeros((60, 40))
    pressed = press(heights, 5.0, gel)
    pixel_w, pixel_h = gel.pixel_size_m
    assert pressed.pressure_pa.sum() * pixel_w * pixel_h == pytest.approx(5.0, rel=1e-4)
    assert np.all(pressed.pressure_pa[~pressed.contact_mask] == 0.0)
    assert np.all(pressed.pressure_pa[pressed.contact_mask] > 0.0)


def wave_along_y(amplitude_m: float, wavelength_m: float) -> ReliefWaves:
    """One sinusoid along the object's y, which is the image's -y when pressing the top face."""
    return ReliefWaves(np.array([[0.0, 2.0 * np.pi / wavelength_m, 0.0]]), np.zeros(1), amplitude_m)


QUIET = ShadingConfig(noise_std=0.0)
FLAT_GEL = GelConfig(thickness_m=1e-3, dome_max_m=0.0)  # a thinner layer: its effect within the gel's size


def flat_sensor() -> TactileSensor:
    return TactileSensor(TactileConfig(gel=FLAT_GEL, shading=QUIET))


def fitted_amplitude(values: np.ndarray, regressors: list[np.ndarray]) -> float:
    """Least-squares fit of values on [1, *regressors]; the norm of the regressors' coefficients."""
    design = np.stack([np.ones(values.size), *(r.ravel() for r in regressors)], axis=1)
    coefficients = np.linalg.lstsq(design, values.ravel(), rcond=None)[0]
    return float(np.hypot(*coefficients[1:]))


def lens_response(wave_number: float, pixel_m: float, sigma_px: float) -> float:
    """Response of OpenCV's Gaussian kernel (the lens blur) to a sampled wave."""
    kernel = cv2.getGaussianKernel(int(round(sigma_px * 8 + 1)) | 1, sigma_px).ravel()
    offsets = np.arange(kernel.size) - kernel.size // 2
    return float(np.sum(kernel * np.cos(wave_number * pixel_m * offsets)))


#: (wavelength / layer thickness, slope 2 pi A / L, force N): complete and partial contact.
SINUSOIDS = [(0.5, 0.05, 5.0), (1.0, 0.05, 5.0), (2.0, 0.05, 5.0), (4.0, 0.05, 5.0), (6.0, 0.05, 5.0),
             (1.0, 0.02, 20.0), (1.0, 0.04, 20.0), (2.0, 0.01, 20.0), (2.0, 0.03, 1.0)]


@pytest.mark.parametrize(("wavelength_per_thickness", "slope", "force_n"), SINUSOIDS)
def test_the_gel_takes_on_a_sinusoid_as_the_elastic_layer_predicts(
        wavelength_per_thickness: float, slope: float, force_n: float) -> None:
    gel = FLAT_GEL
    wavelength = wavelength_per_thickness * gel.thickness_m
    amplitude, k = slope * wavelength / (2 * np.pi), 2 * np.pi / wavelength
    reading = flat_sensor().probe_relief(BOX, wave_along_y(amplitude, wavelength), TOP, DOWN, force_n, 0)
    _, y = pixel_grid(gel)
    measured = fitted_amplitude(reading.deformation_m, [np.cos(k * y), np.sin(k * y)])
    pressure = force_n / (gel.width_m * gel.height_m)
    share = conformity(pressure, full_contact_pressure_pa(amplitude, k, gel))
    expected = amplitude * share * footprint(np.array(k), gel.pixel_size_m[1])
    assert measured == pytest.approx(float(expected), rel=0.02)


def test_a_fixed_slope_is_followed_less_as_the_wavelength_grows_past_the_layer() -> None:
    gel = FLAT_GEL
    shares = []
    for wavelength_per_thickness in (0.5, 1.0, 2.0, 4.0, 6.0):
        wavelength = wavelength_per_thickness * gel.thickness_m
        amplitude = 0.05 * wavelength / (2 * np.pi)
        shares.append(float(conformity(5.0 / (gel.width_m * gel.height_m),
                                       full_contact_pressure_pa(amplitude, 2 * np.pi / wavelength, gel))))
    assert np.all(np.diff(shares) < 0) and shares[0] > 0.95 and shares[-1] < 0.5


@pytest.mark.parametrize(("wavelength_per_thickness", "slope", "force_n"), SINUSOIDS)
def test_the_image_changes_with_the_slope_along_the_leds(
        wavelength_per_thickness: float, slope: float, force_n: float) -> None:
    """Photometric stereo: image change = the LEDs' gain at a pixel x the slope there, blurred by the lens."""
    gel = FLAT_GEL
    sensor = flat_sensor()
    wavelength = wavelength_per_thickness * gel.thickness_m
    amplitude, k = slope * wavelength / (2 * np.pi), 2 * np.pi / wavelength
    flat = sensor.probe_relief(BOX, NO_RELIEF, TOP, DOWN, force_n, 0)
    wavy = sensor.probe_relief(BOX, wave_along_y(amplitude, wavelength), TOP, DOWN, force_n, 0)
    tilt = 1e-3  # the LEDs' gain per unit slope along y, at each pixel, from the same optics
    shader = TactileShader(gel, QUIET)
    tilted = (np.zeros_like(flat.deformation_m), np.full_like(flat.deformation_m, tilt))
    gain = (shader.render(flat.deformation_m, tilted) - shader.render(flat.deformation_m)) * (
        255.0 * QUIET.contrast / tilt)
    _, y = pixel_grid(gel)
    change = wavy.image.astype(np.float64) - flat.image
    exposed = (np.minimum(wavy.image, flat.image) > 0) & (np.maximum(wavy.image, flat.image) < 255)
    exposed[:20] = exposed[-20:] = False  # away from the blur's border; saturated pixels say nothing
    fitted = np.mean([fitted_amplitude(change[..., c][exposed[..., c]],
                                       [(gain[..., c] * np.sin(k * y))[exposed[..., c]],
                                        (gain[..., c] * np.cos(k * y))[exposed[..., c]]]) for c in range(3)])
    pressure = force_n / (gel.width_m * gel.height_m)
    pixel_h = gel.pixel_size_m[1]
    expected = (slope * conformity(pressure, full_contact_pressure_pa(amplitude, k, gel))
                * footprint(np.array(k), pixel_h) * lens_response(k, pixel_h, QUIET.blur_sigma_px))
    assert fitted == pytest.approx(float(expected), rel=0.06)


def grain() -> SurfaceTexture:
    return SurfaceTexture("grain", 12e-6, 1.0e-3, 0.85, 11)


def test_relief_shows_only_where_the_gel_touches() -> None:
    sensor = TactileSensor()  # domed gel, DIGIT noise: a small contact patch in the middle
    plain = sensor.probe_relief(BOX, NO_RELIEF, TOP, DOWN, 3.0, 5)
    textured = sensor.probe(BOX, grain(), TOP, DOWN, 3.0, 5)
    reach = cv2.dilate(textured.contact_mask.astype(np.uint8), np.ones((7, 7), np.uint8)) > 0  # lens blur
    difference = np.abs(textured.image.astype(int) - plain.image).max(axis=2)
    assert textured.contact_mask.mean() < 0.5
    assert difference[~reach].max() == 0
    assert difference[textured.contact_mask].mean() > 3.0


def high_frequency(sensor: TactileSensor, surface: SurfaceTexture, force_n: float) -> float:
    """Fine detail of a press on the box's face: the image minus its 2-px blur, std within the contact."""
    reading = sensor.probe(BOX, surface, TOP, DOWN, force_n, 0)
    contrast = reading.image.astype(np.float32) - sensor.background
    detail = contrast - cv2.GaussianBlur(contrast, (0, 0), 2.0)
    return float(detail[reading.contact_mask].std())


@pytest.mark.parametrize("force_n", [2.0, 10.0])
@pytest.mark.parametrize("finish", ["grain", "cast", "textured", "bisque", "brushed", "enamel"])
def test_a_smoother_finish_never_shows_more_fine_detail(finish: str, force_n: float) -> None:
    sensor = TactileSensor(TactileConfig(gel=QVGA, shading=ShadingConfig(noise_std=0.0)))
    surface = draw_surface(finish, np.random.default_rng(3))
    energies = [high_frequency(sensor, SurfaceTexture(surface.kind, surface.roughness_rms_m * scale,
                                                      surface.wavelength_m, surface.anisotropy, surface.seed),
                               force_n) for scale in (0.0, 0.25, 0.5, 1.0, 2.0)]
    assert np.all(np.diff(energies) >= 0.0), energies


@pytest.mark.parametrize("gel", [GelConfig(), QVGA], ids=["120x160", "240x320"])
def test_rough_finishes_show_more_fine_detail_than_smooth_ones(gel: GelConfig) -> None:
    """Over draws of each finish from the material table, at the DIGIT's noise, same force."""
    sensor = TactileSensor(TactileConfig(gel=gel))
    energy = {finish: [high_frequency(sensor, draw_surface(finish, np.random.default_rng(seed)), 10.0)
                       for seed in range(4)] for finish in (*SMOOTH_FINISHES, "grain", "cast", "textured")}
    smoothest_rough = min(min(energy[f]) for f in ("grain", "cast"))
    roughest_smooth = max(max(energy[f]) for f in SMOOTH_FINISHES)
    assert smoothest_rough > roughest_smooth
    assert np.mean(energy["textured"]) > roughest_smooth


def coherence(image_change: np.ndarray, mask: np.ndarray) -> float:
    """Structure-tensor coherence of an image change inside a mask: 0 isotropic, 1 parallel lines."""
    jxx = jyy = jxy = 0.0
    for channel in range(image_change.shape[2]):
        gx = cv2.Sobel(image_change[..., channel], cv2.CV_64F, 1, 0)[mask]
        gy = cv2.Sobel(image_change[..., channel], cv2.CV_64F, 0, 1)[mask]
        jxx, jyy, jxy = jxx + (gx * gx).sum(), jyy + (gy * gy).sum(), jxy + (gx * gy).sum()
    return float(np.hypot(jxx - jyy, 2.0 * jxy) / (jxx + jyy))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_brushed_steel_shows_its_lay_as_lines_where_the_pitch_resolves_it(seed: int) -> None:
    """At the DIGIT's 320 x 240, a lay of 0.25 mm (two and a half pixels), on a face containing its direction.

    Bisque of the same wavelength, isotropic, shows no direction. (A lay finer than two pixels
    averages out: most No. 4 finishes at the 120 x 160 render, many at 320 x 240.)
    """
    sensor = TactileSensor(TactileConfig(gel=QVGA, shading=QUIET))
    values = {}
    for surface in (SurfaceTexture("brushed", 0.8e-6, 250e-6, 0.95, seed),
                    SurfaceTexture("bisque", 3e-6, 250e-6, 0.05, seed)):
        lay = np.linalg.svd(relief_waves(surface).wave_vectors)[2][-1]  # the waves lie across it
        normal = np.cross(lay, [1.0, 0.0, 0.0] if abs(lay[0]) < 0.9 else [0.0, 1.0, 0.0])
        normal /= np.linalg.norm(normal)
        box = BOX.copy().apply_transform(trimesh.geometry.align_vectors([0.0, 0.0, 1.0], normal))
        plain = sensor.probe_relief(box, NO_RELIEF, 0.03 * normal, -normal, 10.0, 0)
        textured = sensor.probe(box, surface, 0.03 * normal, -normal, 10.0, 0)
        change = textured.image.astype(np.float64) - plain.image
        values[surface.kind] = coherence(change, textured.contact_mask)
    assert values["brushed"] > 0.7 and values["bisque"] < 0.4, values


@pytest.mark.parametrize("gel", [GelConfig(), QVGA], ids=["120x160", "240x320"])
def test_same_seed_same_bytes_at_both_resolutions(gel: GelConfig) -> None:
    first, again = (TactileSensor(TactileConfig(gel=gel)).probe(BOX, grain(), TOP, DOWN, 6.0, 9)
                    for _ in range(2))
    assert first.image.shape == (gel.height_px, gel.width_px, 3)
    assert first.image.tobytes() == again.image.tobytes()
