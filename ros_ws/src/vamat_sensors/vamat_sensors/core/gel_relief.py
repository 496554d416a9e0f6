"""How much of a surface's micro-relief the pressed gel takes on: an elastic layer in partial contact.

The gel's macroscopic press stays the Winkler bed of ``gel`` (the contact patch is centimetres
wide, much wider than the layer is thick). Micro-relief is finer: wavelengths from tens of
micrometres to a few millimetres, at or below the layer's thickness, where neighbouring points of
the elastomer are no longer independent. Each sinusoidal component of the relief is treated as
the classic contact problem of an elastic body pressed onto a rigid wavy surface:

* **Compliance of a bonded layer.** A normal pressure wave p cos(kx) on a half-space displaces
  its surface by 2 p cos(kx) / (E* k), E* = E / (1 - nu^2) (Johnson, "Contact Mechanics",
  1985, ch. 13). The gel is a layer of thickness h bonded to the sensor's rigid window; for an
  incompressible elastomer (silicone: nu = 0.5, so E* = 4 E / 3) with a frictionless surface
  the layer's compliance is the half-space's times

      S(kh) = (sinh 2kh - 2kh) / (cosh 2kh + 2 (kh)^2 + 1),

  which tends to 1 for relief much shorter than the layer (kh >> 1) and to (2/3) (kh)^3 for
  relief much longer: a thin bonded layer is stiff against waves it cannot squeeze sideways.
  (The tests check S against Navier's equations solved numerically.)
* **Complete and partial contact.** Pressed with mean pressure p onto a wave of amplitude D,
  the gel touches it everywhere once p reaches p* = D / compliance = E* D k / (2 S(kh)) (for
  the half-space Westergaard's p* = pi E* D / L). Below p* it touches only the crests;
  Westergaard's pressure distribution then has a fundamental of p (2 - s), s = p / p*, so the
  gel's surface takes on the fraction s (2 - s) of the wave's amplitude (exact for the
  half-space, used for the layer too). The mean pressure is the Winkler bed's local pressure:
  where the gel does not touch, no relief shows.
* **Superposition.** A relief made of many waves is treated wave by wave under the same local
  pressure: each follows its own conformity. This neglects the waves' interaction in partial
  contact (a crest of one wave unloads another), which matters only near the contact's rim.

What the camera then resolves of the conformed gel (its pixel footprint, the coating, the lens
blur and the noise) is the optics' part, in ``tactile`` and ``tactile_shading``.
"""

from __future__ import annotations

import numpy as np

from vamat_sensors.core.gel import GelConfig

#: The elastomer's plane-strain modulus over its Young's modulus: 1 / (1 - nu^2) at nu = 0.5.
INCOMPRESSIBLE_MODULUS_RATIO = 4.0 / 3.0


def layer_compliance_ratio(kh: np.ndarray | float) -> np.ndarray:
    """Return S(kh): a bonded incompressible layer's compliance to a pressure wave, over the half-space's.

    ``kh`` is the wave number times the layer's thickness. Written with exp(-2kh) so that large
    kh (short relief on a thick gel) does not overflow.
    """
    x = np.asarray(kh, dtype=np.float64)
    decay = np.exp(-2.0 * x)
    numerator = 1.0 - decay * decay - 4.0 * x * decay  # (sinh 2x - 2x) * 2 e^{-2x}
    denominator = 1.0 + decay * decay + 2.0 * (2.0 * x * x + 1.0) * decay  # (cosh 2x + 2x^2 + 1) * 2 e^{-2x}
    small = x < 1e-2  # the difference above cancels; its series: S ~ (2/3) x^3
    return np.where(small, (2.0 / 3.0) * x**3, numerator / denominator)


def full_contact_pressure_pa(amplitude_m: np.ndarray | float, wave_number: np.ndarray | float,
                             gel: GelConfig) -> np.ndarray:
    """Return p*: the mean pressure at which the gel touches a relief wave over its whole period.

    Infinite for a wave the layer cannot follow at all (wave number 0: a uniform offset).
    """
    k = np.asarray(wave_number, dtype=np.float64)
    modulus = INCOMPRESSIBLE_MODULUS_RATIO * gel.stiffness_pa
    ratio = layer_compliance_ratio(k * gel.thickness_m)
    demand = modulus * np.abs(amplitude_m) * k / 2.0
    return np.divide(demand, ratio, out=np.full(np.broadcast(demand, ratio).shape, np.inf), where=ratio > 0)


def conformity(pressure_pa: np.ndarray | float, full_contact_pa: np.ndarray | float) -> np.ndarray:
    """Return the share of a relief wave's amplitude the gel takes on: s (2 - s), s = p / p* up to 1.

    0 where the gel does not press (p = 0), 1 once contact is complete (at once for a flat wave).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.asarray(pressure_pa, dtype=np.float64) / np.asarray(full_contact_pa, dtype=np.float64)
    share = np.clip(np.nan_to_num(share, nan=0.0, posinf=1.0), 0.0, 1.0)
    return share * (2.0 - share)
