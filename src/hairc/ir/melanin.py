"""Hair colour from its pigments: Chiang et al. 2016 ("A Practical and Controllable Hair and
Fur Model for Production Path Tracing", §4.2), which the compiler, the built-in renderer, the
exporters and the Mitsuba engine share.

A fibre's absorption per unit of its radius is linear in its two melanin concentrations
(d'Eon et al. 2011's coefficients, the ones Chiang et al., pbrt and Mitsuba use):

    sigma_a = eumelanin * (0.419, 0.697, 1.37) + pheomelanin * (0.187, 0.4, 1.05)

Chiang et al. fit the absorption that gives a head of hair of (linear) colour c, for an
azimuthal roughness beta_n, by path tracing their own model (their Eq. 9):

    sigma_a = (ln c / D(beta_n))^2,
    D(b) = 5.969 - 0.215 b + 2.532 b^2 - 10.73 b^3 + 5.574 b^4 + 0.245 b^5

so the colour a given absorption shows is its inverse, c = exp(-D(beta_n) sqrt(sigma_a)). With
beta_n = 0.3 (Mitsuba's default, which the Mitsuba engine uses) D = 5.889. That colour is what
hairc calls the hair colour of a melanin: the IR holds it sRGB-encoded beside the melanin, so
every reader of `Render.hair_colour` (the built-in renderer, the exporters) shows the pigments,
and the path tracer, given a plain colour, inverts the same fit to an absorption. No melanin
gives white (c = 1); more eumelanin is darker; pheomelanin absorbs blue most, so it reddens.

Pure Python, so the compiler needs no numpy; the sRGB colour is rounded to 6 decimals so the
IR prints the same on every machine (libm's last bit may differ between platforms)."""

from __future__ import annotations

import math

from .base import Colour, Vec3

EUMELANIN_SIGMA_A: Vec3 = (0.419, 0.697, 1.37)  # per unit concentration and fibre radius
PHEOMELANIN_SIGMA_A: Vec3 = (0.187, 0.4, 1.05)
AZIMUTHAL_ROUGHNESS = 0.3  # beta_n of the fit (Mitsuba's hair BSDF default)


def colour_exponent(beta_n: float = AZIMUTHAL_ROUGHNESS) -> float:
    """D(beta_n) of Chiang et al. 2016, Eq. 9."""
    b = beta_n
    return 5.969 - 0.215 * b + 2.532 * b**2 - 10.73 * b**3 + 5.574 * b**4 + 0.245 * b**5


def melanin_absorption(eumelanin: float, pheomelanin: float) -> Vec3:
    """sigma_a (R, G, B) per unit fibre radius of these melanin concentrations."""
    e, p = EUMELANIN_SIGMA_A, PHEOMELANIN_SIGMA_A
    return (
        eumelanin * e[0] + pheomelanin * p[0],
        eumelanin * e[1] + pheomelanin * p[1],
        eumelanin * e[2] + pheomelanin * p[2],
    )


def absorption_colour(sigma_a: Vec3, beta_n: float = AZIMUTHAL_ROUGHNESS) -> Vec3:
    """The linear colour (0..1) hair of absorption `sigma_a` shows: exp(-D sqrt(sigma_a))."""
    d = colour_exponent(beta_n)
    r, g, b = (math.exp(-d * math.sqrt(max(s, 0.0))) for s in sigma_a)
    return (r, g, b)


def colour_absorption(linear: Vec3, beta_n: float = AZIMUTHAL_ROUGHNESS) -> Vec3:
    """The absorption that makes hair of this linear colour (Chiang et al. 2016, Eq. 9); a
    channel is clamped to [1e-6, 1] first (0 would need infinite absorption)."""
    d = colour_exponent(beta_n)
    r, g, b = ((math.log(min(max(c, 1e-6), 1.0)) / d) ** 2 for c in linear)
    return (r, g, b)


def _encode(c: float) -> float:
    c = min(max(c, 0.0), 1.0)
    return 12.92 * c if c <= 0.0031308 else 1.055 * c ** (1.0 / 2.4) - 0.055


def melanin_colour(eumelanin: float, pheomelanin: float) -> Colour:
    """The sRGB-encoded hair colour (0..1) of these melanin concentrations, as the IR holds it."""
    linear = absorption_colour(melanin_absorption(eumelanin, pheomelanin))
    r, g, b = (round(_encode(c), 6) for c in linear)
    return (r, g, b)
