"""Random road profiles of ISO 8608 (two tracks, left and right), as a heightmap terrain.

ISO 8608:2016, *Mechanical vibration - Road surface profiles - Reporting of measured data*,
describes a road's vertical profile as a stationary Gaussian random process whose one-sided
displacement power spectral density (PSD) in the spatial frequency n [cycles/m] is

    Gd(n) = Gd(n0) * (n / n0) ** (-w),      n0 = 0.1 cycles/m,   w = 2 (the waviness),

and classifies roads A (very good) to H (very poor) by Gd(n0): each class spans a factor 4,
its geometric mean (:data:`ROAD_CLASSES`, ISO 8608:2016 Table 1 / 1995 Table 1, "degree of
roughness Gd(n0) [10^-6 m^3], geometric mean") is 16, 64, 256, ... 262 144 x 10^-6 m^3. The
standard gives the same classes in the angular spatial frequency Omega = 2 pi n [rad/m],
``Gd(Omega0 = 1 rad/m)`` = 1, 4, 16, ... 16 384 x 10^-6 m^3 (its second column, the values
Chrono::Vehicle's ``RandomSurfaceTerrain`` uses); :func:`angular_gd` converts, and the tests
check one table against the other. The standard's band of spatial frequencies is
0.011 <= n <= 2.83 cycles/m (:data:`ISO_BAND`), wavelengths 0.35 m to 90 m.

Left-right coherence. Two parallel tracks a distance b apart (the wheels' lateral spacing, the
track width) see correlated profiles. The default model is the isotropic road of Kamash & Robson
(1978, "The application of isotropy in road surface modelling", J. Sound Vib. 57(1), 89-100)
in the closed form of Bogsjö (2007, "Evaluation of stochastic models of parallel road tracks",
Probab. Eng. Mech. 22(4), 362-370): a 2-D surface whose statistics do not depend on direction
has, when its 1-D PSD along any line is ``Gd(n) ~ n**-w``, the 2-D PSD ``S(k) ~ k**-(w + 1)``
(k the radial wavenumber), and the cross-spectrum of two lines b apart is real, with

    rho(n) = G_lr(n) / Gd(n) = 2**(1 - nu) / Gamma(nu) * a**nu * K_nu(a),
    a = 2 pi n b,   nu = w / 2,

K_nu the modified Bessel function of the second kind (for w = 2: ``rho = a K_1(a)``). It
follows from ``integral_0^inf cos(a m) (m^2 + n^2)**-(nu + 1/2) dm``
``= sqrt(pi) / Gamma(nu + 1/2) * (a / 2n)**nu K_nu(a n)`` (Gradshteyn & Ryzhik 3.771.2)
divided by its value at a = 0. The magnitude-squared coherence that ``scipy.signal.coherence``
estimates is ``rho(n)**2`` (:func:`isotropic_coherence`). ``correlation="correlated"`` gives two
identical tracks (rho = 1), ``"independent"`` two independent ones (rho = 0). (Chrono::Vehicle's
correlated presets use instead the empirical fit of Ammon & Bormann,
``(1 + (Omega b**a / Omega_p)**w)**-p`` with per-class constants; measured coherences fit it better
than the isotropic model ("Model of coherence function of road unevenness in parallel tracks for
vehicle simulation", a fit to 3492 road records), but the isotropic model is the one with no
fitted constant: it follows from the PSD and isotropy alone, Dodds & Robson 1973.)

Synthesis. Each track is a sum of harmonics on the FFT grid ``n_k = k / L_gen`` (spectral
representation, e.g. Cebon 1999, *Handbook of Vehicle-Road Interaction*, ch. 2): the right
track's harmonic is ``Re(Z_k exp(2 pi i n_k x))`` with ``Z_k = sqrt(Gd(n_k) dn) (xi + i eta)``, xi, eta
independent standard normal (a Gaussian process, variance ``Gd(n_k) dn`` per harmonic, dn = 1/L_gen), for ``n_min <= n_k <= n_max``
(the band, :data:`ISO_BAND` by default), none elsewhere; the left track's is
``rho Z_R + sqrt(1 - rho^2) Z'`` with Z' independent of Z_R and distributed alike, so both have
the PSD Gd and their coherence is exactly rho^2. The profiles are generated over
``L_gen = max(length, floor(1 / (n_min dx)) dx)`` (so that the band's longest wavelength, just
under ``1 / n_min``, is present even on a short road) and the first ``length`` metres kept; ``numpy.random.default_rng(seed)`` draws
them (same seed, same road).

Between and outside the tracks. The road is stored as a :class:`swmr.terrain.Heightmap` (grid
spacing ``dx`` along x, bilinear interpolation) on lateral grid lines out to ``width / 2``, two of
them the tracks at ``y = -track/2`` (right) and ``y = +track/2`` (left). ``surface`` picks the
heights between and outside the tracks:

- ``"tracks"`` (default): the two profiles alone; in between a quintic smoothstep blend of the
  two (``h = (1 - s(u)) h_R + s(u) h_L``, ``u = y / track + 1/2``, sampled at :data:`BLEND_CELLS`
  cells, so its lateral slope is nearly zero at the tracks), outside them the nearest track's
  profile. Continuous, slopes bounded, but not a sample of the spectrum: a wheel between the
  tracks, or a path that turns, sees the blend.
- ``"2d"``: a 2-D surface from the same spectrum, on lateral lines ``dy`` apart (or a little
  closer, so that the tracks are lines). Per spatial frequency n_k the complex amplitudes of all
  the lines are jointly Gaussian, line i and line j correlated by ``rho(n_k, |y_i - y_j|)``: the
  spectral representation of the isotropic surface of Kamash & Robson, band-limited in n along x.
  Every line has the PSD Gd(n), every pair of lines the isotropic coherence at their distance (the
  two tracks as in the two-track model, but another draw of it), so a wheel anywhere on the grid,
  and a turning path, sees one consistent random surface. ``correlation="correlated"`` makes
  every line the same profile (a road level across), ``"independent"`` is refused. The band
  limits are those of the x direction: along a path at an angle theta to x, the band generated is
  [n_min, n_max] / cos(theta) (for the heading changes of a manoeuvre, theta < 20 deg, at most 6 %
  higher); lateral wavelengths shorter than about 2 dy are smoothed by the bilinear grid.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from swmr import limits, validate
from swmr.errors import ParameterError
from swmr.terrain import DEFAULT_MU, Heightmap

N0 = 0.1
"""ISO 8608's reference spatial frequency n0 [cycles/m]."""

OMEGA0 = 1.0
"""ISO 8608's reference angular spatial frequency Omega0 [rad/m]."""

ROAD_CLASSES = {
    "A": 16e-6, "B": 64e-6, "C": 256e-6, "D": 1024e-6,
    "E": 4096e-6, "F": 16384e-6, "G": 65536e-6, "H": 262144e-6,
}
"""ISO 8608 road class -> geometric-mean Gd(n0) [m^3] at n0 = 0.1 cycles/m, w = 2 (the standard's
Table 1; each class spans Gd(n0)/2 to 2 Gd(n0), class A from 0)."""

ISO_BAND = (0.011, 2.83)
"""ISO 8608's range of spatial frequencies [cycles/m] (wavelengths 90 m to 0.35 m): the default band."""

CORRELATIONS = ("isotropic", "correlated", "independent")
"""The left-right coherence models (see the module docstring)."""

SURFACES = ("tracks", "2d")
"""How the heights between and outside the tracks are made (see the module docstring)."""

BLEND_CELLS = 8
"""Lateral grid cells of the blend between the tracks."""

DEFAULT_TRACK = 3.4
"""Default track width [m]: the paper robot's (swmr.PAPER's wheels at y = +-1.7 m)."""


def displacement_psd(n, gd_n0: float, waviness: float = 2.0):
    """ISO 8608's one-sided displacement PSD ``Gd(n) = Gd(n0) (n / n0)**-w`` [m^3] at spatial
    frequencies ``n`` [cycles/m] (> 0), ``gd_n0`` [m^3], waviness ``w`` [-]."""
    return gd_n0 * (np.asarray(n, dtype=float) / N0) ** (-waviness)


def angular_gd(gd_n0: float, waviness: float = 2.0) -> float:
    """``Gd(Omega0)`` [m^3] at Omega0 = 1 rad/m of the PSD in angular spatial frequency
    (``Gd(Omega) = Gd(n) / 2 pi`` at ``Omega = 2 pi n``, ISO 8608:2016 section 5.3), from ``Gd(n0)``."""
    return gd_n0 * (OMEGA0 / (2.0 * math.pi * N0)) ** (-waviness) / (2.0 * math.pi)


def isotropic_rho(n, separation: float, waviness: float = 2.0):
    """Normalized cross-spectrum ``rho(n)`` [-] of two parallel tracks ``separation`` [m] apart on an
    isotropic road (Kamash & Robson 1978; Bogsjö 2007: ``2**(1-nu)/Gamma(nu) a**nu K_nu(a)``,
    ``a = 2 pi n b``, ``nu = w/2``), at spatial frequencies ``n`` [cycles/m]; 1 at a = 0."""
    from scipy.special import gamma, kv

    nu = waviness / 2.0
    a = 2.0 * math.pi * np.abs(np.asarray(n, dtype=float)) * separation
    with np.errstate(invalid="ignore", over="ignore"):
        rho = 2.0 ** (1.0 - nu) / gamma(nu) * a**nu * kv(nu, a)
    return np.where(a > 0.0, np.nan_to_num(rho, nan=0.0), 1.0)


def isotropic_coherence(n, separation: float, waviness: float = 2.0):
    """Magnitude-squared coherence ``rho(n)**2`` [-] of the isotropic model (what
    ``scipy.signal.coherence`` estimates), see :func:`isotropic_rho`."""
    return isotropic_rho(n, separation, waviness) ** 2


def _cholesky_psd(r: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors ``L`` (``L L^T = r``) of a stack of positive semi-definite matrices
    ``r``, shape ``(c, m, m)``, with unit diagonal (correlation matrices), column by column
    (Cholesky-Banachiewicz) in plain numpy, vectorized over the stack. A pivot below 1e-10 (a line
    that is, to round-off, a combination of the previous ones) gets a zero column. Plain numpy,
    not LAPACK: hundreds of small factorizations are cheaper here than the threaded LAPACK calls,
    which stall on a loaded machine."""
    m = r.shape[-1]
    low = np.zeros_like(r)
    for j in range(m):
        s = r[:, j:, j] - np.einsum("cik,ck->ci", low[:, j:, :j], low[:, j, :j])
        ok = s[:, 0] > 1e-10
        pivot = np.sqrt(np.where(ok, s[:, 0], 1.0))
        low[:, j:, j] = np.where(ok[:, None], s / pivot[:, None], 0.0)
    return low


def _smoothstep5(u):
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u))


class ISO8608Road(Heightmap):
    """A random road of ISO 8608, two correlated tracks, as a heightmap (see the module docstring).

    Args:
        road_class: ISO 8608 class "A" to "H" (:data:`ROAD_CLASSES`), or None with ``gd_n0``.
        length: Road length along x [m], from ``start``.
        seed: Seed of ``numpy.random.default_rng`` (an int >= 0): the same seed gives the same road.
        dx: Grid spacing along x [m]; at most ``1 / (2 n_max)`` (the band's highest frequency must
            be below the grid's Nyquist frequency).
        track: Lateral distance between the right (y = -track/2) and left (y = +track/2) tracks
            [m], the wheels' lateral spacing.
        correlation: "isotropic" (Kamash & Robson's coherence), "correlated" (identical tracks) or
            "independent".
        gd_n0: Gd(n0) [m^3] instead of a class (then ``road_class`` must be None).
        waviness: w [-], 0 < w <= 5 (ISO 8608: 2).
        n_min, n_max: The band of spatial frequencies generated [cycles/m] (ISO 8608's by default).
        start: x of the road's first grid line [m].
        lead_in: Length [m] over which the profiles fade in from level 0 at ``start`` (a quintic
            smoothstep factor; 0: none), e.g. so that a robot starts on level ground.
        width: Lateral extent of the grid [m], centred on y = 0 (default ``track + 4``), > track.
        surface: "tracks" (two profiles, blended between) or "2d" (a 2-D surface of the spectrum).
        dy: Largest lateral grid spacing [m] of ``surface="2d"`` (default 0.1; refused with the other
            surface, where it would change nothing; cost ~ (width / dy)^3 per
            frequency: 0.13 s for 200 m of the default road, 75 lines).
        mu: Tire-road friction coefficient [-].

    Attributes:
        right, left: The two profiles [m] at the grid's x (``self.x``).
        road_class, gd_n0, waviness, seed, correlation, ...: As given (``parameters()``).

    Raises:
        ParameterError: Naming the argument, for an unknown class, correlation or surface, a length, dx,
            track or band out of range, dx too coarse for the band, or a grid too large
            (:data:`swmr.limits.MAX_HEIGHTMAP_CELLS`).
    """

    def __init__(self, road_class: str | None = "C", length: float = 100.0, seed: int = 0, *, dx: float = 0.05,
                 track: float = DEFAULT_TRACK, correlation: str = "isotropic", gd_n0: float | None = None,
                 waviness: float = 2.0, n_min: float = ISO_BAND[0], n_max: float = ISO_BAND[1],
                 start: float = -10.0, lead_in: float = 0.0, width: float | None = None, surface: str = "tracks",
                 dy: float | None = None, mu: float = DEFAULT_MU):
        if gd_n0 is None:
            if not isinstance(road_class, str) or road_class.upper() not in ROAD_CLASSES:
                raise ParameterError("road_class", road_class, f"must be one of {sorted(ROAD_CLASSES)} (ISO 8608), "
                                     "or None with gd_n0")
            road_class = road_class.upper()
            gd_n0 = ROAD_CLASSES[road_class]
        else:
            if road_class is not None:
                raise ParameterError("road_class", road_class, "must be None when gd_n0 is given")
            gd_n0 = validate.positive("gd_n0", gd_n0, "[m^3]")
        waviness = validate.positive("waviness", waviness, "[-]")
        if waviness > 5.0:
            raise ParameterError("waviness", waviness, "must be <= 5 [-] (ISO 8608: w = 2; measured roads 1.5 to 3.5)")
        length = validate.positive("length", length, "[m]")
        dx = validate.positive("dx", dx, "[m]")
        track = validate.positive("track", track, "[m]")
        start = validate.finite("start", start, "[m]")
        lead_in = validate.non_negative("lead_in", lead_in, "[m]")
        if lead_in > length:
            raise ParameterError("lead_in", lead_in, f"must be <= length = {length} [m]")
        width = track + 4.0 if width is None else validate.positive("width", width, "[m]")
        if width <= track:
            raise ParameterError("width", width, f"must be > track = {track} [m] (the grid holds both tracks)")
        n_min = validate.positive("n_min", n_min, "[cycles/m]")
        n_max = validate.positive("n_max", n_max, "[cycles/m]")
        if n_max <= n_min:
            raise ParameterError("n_max", n_max, f"must be > n_min = {n_min} [cycles/m]")
        if dx > 1.0 / (2.0 * n_max):
            raise ParameterError("dx", dx, f"is too coarse for the band: must be <= 1 / (2 n_max) = "
                                 f"{1.0 / (2.0 * n_max):.6g} [m] (n_max = {n_max} cycles/m below the grid's Nyquist)")
        if correlation not in CORRELATIONS:
            raise ParameterError("correlation", correlation, f"must be one of {list(CORRELATIONS)}")
        if surface not in SURFACES:
            raise ParameterError("surface", surface, f"must be one of {list(SURFACES)}")
        if surface == "2d" and correlation == "independent":
            raise ParameterError("correlation", correlation, "must be 'isotropic' or 'correlated' with surface = '2d' "
                                 "(independent lines a few centimetres apart are no road)")
        if dy is not None and surface != "2d":  # it would change nothing: a sweep over it would be a fake axis
            raise ParameterError("dy", dy, "applies to surface = '2d' only (the lateral lines of the 2-D surface)")
        dy = validate.positive("dy", 0.1 if dy is None else dy, "[m]")
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ParameterError("seed", seed, "must be an integer >= 0")
        if length / dx > limits.MAX_HEIGHTMAP_CELLS:
            raise ParameterError("length", length, f"with dx = {dx} m gives more than {limits.MAX_HEIGHTMAP_CELLS} "
                                 "grid points (swmr.limits.MAX_HEIGHTMAP_CELLS)")
        if 1.0 / (n_min * dx) > limits.MAX_HEIGHTMAP_CELLS:
            raise ParameterError("n_min", n_min, f"with dx = {dx} m needs more than {limits.MAX_HEIGHTMAP_CELLS} points "
                                 "a profile (its longest wave 1 / n_min; swmr.limits.MAX_HEIGHTMAP_CELLS)")
        nx = math.floor(length / dx + 1e-9) + 1
        if nx < 2:
            raise ParameterError("length", length, f"must be at least dx = {dx} [m]")
        # L_gen = n_gen dx at most 1 / n_min, so that the first harmonic 1 / L_gen is in the band
        n_gen = max(nx - 1, math.floor(1.0 / (n_min * dx)))
        if surface == "tracks":
            ny = BLEND_CELLS + 3
        else:  # lateral lines dy apart or closer, two of them the tracks, out to width / 2 or a little beyond
            inner = max(math.ceil(track / dy - 1e-9), 1)
            dy = track / inner
            outer = max(math.ceil((width - track) / 2.0 / dy - 1e-9), 1)
            ny = inner + 2 * outer + 1
        if nx * ny > limits.MAX_HEIGHTMAP_CELLS or n_gen > limits.MAX_HEIGHTMAP_CELLS:
            raise ParameterError("length", length, f"with dx = {dx} m gives {max(nx * ny, n_gen)} grid points, more "
                                 f"than {limits.MAX_HEIGHTMAP_CELLS} (swmr.limits.MAX_HEIGHTMAP_CELLS)")

        self.road_class, self.gd_n0, self.waviness, self.seed = road_class, float(gd_n0), waviness, int(seed)
        self.length, self.dx, self.track, self.correlation = length, dx, track, correlation
        self.n_min, self.n_max, self.start, self.lead_in, self.width = n_min, n_max, start, lead_in, width
        self.surface, self.dy = surface, (dy if surface == "2d" else None)

        x = start + dx * np.arange(nx)
        fade = _smoothstep5(np.clip((x - start) / lead_in, 0.0, 1.0)) if lead_in > 0.0 else np.ones(nx)
        half = track / 2.0
        if surface == "tracks":
            right, left = self._profiles(nx, n_gen)
            right, left = right * fade, left * fade
            u = np.linspace(0.0, 1.0, BLEND_CELLS + 1)
            s = _smoothstep5(u)
            y = np.concatenate([[-width / 2.0], -half + track * u, [width / 2.0]])
            z = np.empty((nx, ny))
            z[:, 1:-1] = (1.0 - s)[None, :] * right[:, None] + s[None, :] * left[:, None]
            z[:, 0], z[:, -1] = right, left
        else:
            y = -half - outer * dy + dy * np.arange(ny)
            y[outer], y[outer + inner] = -half, half  # exactly (not rounded), and the edges symmetric
            y[0], y[-1] = -(half + outer * dy), half + outer * dy
            z = self._surface(nx, n_gen, y) * fade[:, None]
            right, left = z[:, outer].copy(), z[:, outer + inner].copy()
        self.right, self.left = right, left
        name = f"class {road_class}" if road_class else f"Gd(n0) = {gd_n0:.3g} m^3"
        super().__init__(x, y, z, source=f"ISO 8608 road ({name}, seed {seed})", mu=mu)

    def _profiles(self, nx: int, n_gen: int) -> tuple[np.ndarray, np.ndarray]:
        """The right and left profiles [m] at the ``nx`` grid points (see the module docstring)."""
        rng = np.random.default_rng(self.seed)
        k = np.arange(n_gen // 2 + 1)
        dn = 1.0 / (n_gen * self.dx)
        n = k * dn
        band = (n >= self.n_min) & (n <= self.n_max) & (k > 0) & (2 * k < n_gen)  # not DC, not Nyquist
        amp = np.zeros(k.size)
        amp[band] = np.sqrt(displacement_psd(n[band], self.gd_n0, self.waviness) * dn)

        def draw():
            return amp * (rng.standard_normal(k.size) + 1j * rng.standard_normal(k.size))

        z_right = draw()
        if self.correlation == "correlated":
            z_left = z_right
        else:
            z_other = draw()
            if self.correlation == "independent":
                z_left = z_other
            else:
                rho = isotropic_rho(n, self.track, self.waviness)
                z_left = rho * z_right + np.sqrt(1.0 - rho**2) * z_other
        # h(x_j) = sum_k Re(Z_k exp(2 pi i n_k x_j)) = irfft(Z n_gen / 2) (irfft doubles 0 < k < n_gen/2)
        right = np.fft.irfft(z_right * (n_gen / 2.0), n=n_gen)
        left = np.fft.irfft(z_left * (n_gen / 2.0), n=n_gen)
        idx = np.arange(nx) % n_gen  # nx - 1 <= n_gen: only the last point may wrap (periodic)
        return right[idx], left[idx]

    def _surface(self, nx: int, n_gen: int, y: np.ndarray) -> np.ndarray:
        """Heights [m], shape ``(nx, len(y))``, of the 2-D surface on the lateral lines ``y`` [m]
        (see the module docstring): per spatial frequency n_k, the lines' complex amplitudes are
        jointly Gaussian with covariance ``2 Gd(n_k) dn rho(n_k, |y_i - y_j|)``, drawn through the
        Cholesky factor of that correlation matrix (positive semi-definite: rho is the Fourier
        transform of the isotropic spectrum in the lateral wavenumber), :func:`_cholesky_psd`."""
        rng = np.random.default_rng(self.seed)
        k = np.arange(n_gen // 2 + 1)
        dn = 1.0 / (n_gen * self.dx)
        n = k * dn
        ks = np.flatnonzero((n >= self.n_min) & (n <= self.n_max) & (k > 0) & (2 * k < n_gen))
        amp = np.sqrt(displacement_psd(n[ks], self.gd_n0, self.waviness) * dn)
        xi = rng.standard_normal((ks.size, y.size)) + 1j * rng.standard_normal((ks.size, y.size))
        spectrum = np.zeros((k.size, y.size), dtype=complex)
        if self.correlation == "correlated":
            spectrum[ks] = (amp * xi[:, 0])[:, None]
        else:
            lag = np.abs(np.arange(y.size)[:, None] - np.arange(y.size)[None, :])  # the lines are dy apart
            dy = (y[-1] - y[0]) / (y.size - 1)
            for c in range(0, ks.size, 256):  # 256 correlation matrices at a time
                rho = isotropic_rho(n[ks[c:c + 256], None], dy * np.arange(y.size), self.waviness)[:, lag]
                root = _cholesky_psd(rho)
                spectrum[ks[c:c + 256]] = amp[c:c + 256, None] * np.einsum("cij,cj->ci", root, xi[c:c + 256])
        field = np.fft.irfft(spectrum * (n_gen / 2.0), n=n_gen, axis=0)
        return field[np.arange(nx) % n_gen]

    def parameters(self) -> dict:
        """The arguments that rebuild this road (``ISO8608Road(**road.parameters())``)."""
        return {
            "road_class": self.road_class, "length": self.length, "seed": self.seed, "dx": self.dx,
            "track": self.track, "correlation": self.correlation,
            "gd_n0": None if self.road_class else self.gd_n0, "waviness": self.waviness,
            "n_min": self.n_min, "n_max": self.n_max, "start": self.start, "lead_in": self.lead_in,
            "width": self.width, "surface": self.surface, "dy": self.dy,
            "mu": float(self.mu),
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.parameters().items() if v is not None)
        return f"ISO8608Road({args})"

    def to_heightmap(self) -> Heightmap:
        """The same grid as a plain :class:`swmr.terrain.Heightmap` (copies of x, y, z [m], mu)."""
        return Heightmap(self.x.copy(), self.y.copy(), self.z.copy(), source=self.source, mu=self.mu)

    def save(self, path: str | Path) -> Path:
        """Write the grid as an ``.npz`` heightmap (arrays x, y, z [m] and mu [-]) that
        :meth:`swmr.terrain.Heightmap.load` reads; returns the path.

        Raises:
            ParameterError: If ``path`` does not end in ``.npz``.
        """
        path = Path(path)
        if path.suffix.lower() != ".npz":
            raise ParameterError("path", str(path), "must end in .npz (a heightmap archive of x, y, z, mu)")
        np.savez(path, x=self.x, y=self.y, z=self.z, mu=np.asarray(self.mu, dtype=float))
        return path
