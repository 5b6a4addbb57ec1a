"""FE against the 1D exact model for a family of geometries, cached on disk.

For a device and variants of its beam (the same body, electrodes and material), the first drive
and sense frequencies of

* the 1D exact model (:func:`beamgyro.structure.modes.natural_frequencies`, unloaded),
* the FE solid at level L with its two-level refinement estimate (levels L − 1, L),
* the FE solid with the body's cells 1000 × stiffer (the 1D model's rigid body),

and, for the device itself, the static pull-in voltages (FE local and lumped gap, 1D exact).
FE at report accuracy costs seconds per geometry, so the numbers are cached as one JSON file
per (device, geometries, options) in :func:`beamgyro._core.codecache.cache_directory` (key: the hash
of the FE sources and of the 1D model's (modes, equilibrium, statics, model), the scikit-fem
version, the device serialisation and the options;
``BEAMGYRO_NO_CACHE=1`` disables it). A file that does not parse or whose key differs is
recomputed.

The package ships the numbers of the built-in thesis device's report (:data:`SEED_DIRECTORY`,
written by ``scripts/build_fem_seeds.py``), so that a fresh install's first report does not
spend its FE seconds: a missing cache entry is looked up there under the *portable* key (the
same hash without the scikit-fem version; the seed is what this version of the sources
computes). ``tests/test_firstrun.py`` fails when the seed is stale (a source in the key
changed without rebuilding it) or when it differs from a fresh computation.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

from beamgyro._core.result import Result
from beamgyro.device import Device
from beamgyro.fem.elasticity import MaterialOptions
from beamgyro.fem.mesh import MeshOptions
from beamgyro.fem.modal import ModalOptions, fem_modes
from beamgyro.fem.refine import estimate_from
from beamgyro.fem.static import FemStaticOptions, fem_pull_in

__all__ = ["SEED_DIRECTORY", "GeometryComparison", "build_seed", "compare_geometries",
           "default_variants", "seed_path", "variant"]

#: body stiffness factor of the "rigid body" FE runs
RIGID_FACTOR = 1e3
#: shipped comparisons (the thesis device's report), ``fem_compare_{portable key}.json``
SEED_DIRECTORY = Path(__file__).with_name("_seeds")


def variant(device: Device, name: str, length: float | None = None,
            width: float | None = None, thickness: float | None = None,
            body: bool = True) -> Device:
    """``device`` with its beam changed (SI) and, when ``body`` is False, no end body.

    Parameters
    ----------
    device : Device
        The device to vary (body, electrodes and material are kept).
    name : str
        Name of the variant (the new ``device.name``).
    length, width, thickness : float or None, optional
        New beam length, width and thickness [m]; None keeps the device's value.
    body : bool, optional
        False removes the end body (``device.body = None``).

    Returns
    -------
    Device
        A copy of ``device`` with the changed beam (``device`` itself is not modified).
    """
    beam = device.beam.model_dump()
    for key, val in (("length", length), ("width", width), ("thickness", thickness)):
        if val is not None:
            beam[key] = val
    update = {"name": name, "beam": beam}
    if not body:
        update["body"] = None
    return device.model_copy(update=update)


def default_variants(device: Device) -> list[Device]:
    """The device and four beam variants of it (see :func:`variant`).

    The device, a slender variant (2 L), a short thick beam (L = 100 µm, 10 × 10 µm) with
    the device's body, that beam bare, and a stub (L = 40 µm, 10 × 10 µm, bare).

    Parameters
    ----------
    device : Device
        The device.

    Returns
    -------
    list of Device
        The five geometries, ``device`` first.
    """
    return [device, variant(device, "slender (2 L)", length=2 * device.beam.length),
            variant(device, "short thick (100 µm, 10×10 µm)", 100e-6, 10e-6, 10e-6),
            variant(device, "short thick, no body", 100e-6, 10e-6, 10e-6, body=False),
            variant(device, "stub (40 µm, 10×10 µm), no body", 40e-6, 10e-6, 10e-6,
                    body=False)]


@dataclass(frozen=True, eq=False, repr=False)
class GeometryComparison(Result):
    """FE vs 1D for one geometry.

    Frequencies in Hz; ``fe_error_*``: discretisation error estimate of the FE value;
    ``rigid_*``: FE with a 1000 × stiffer body.

    Attributes
    ----------
    name : str
        Name of the geometry (the device's name).
    slenderness : float
        Beam slenderness L / max(width, thickness).
    exact_drive_hz, exact_sense_hz : float
        First drive and sense natural frequencies of the 1D exact model (unloaded) [Hz].
    fe_drive_hz, fe_sense_hz : float
        First drive and sense frequencies of the FE solid at the finest level [Hz].
    fe_error_drive_hz, fe_error_sense_hz : float
        Two-level Richardson estimate of the discretisation error of ``fe_*_hz`` [Hz].
    rigid_drive_hz, rigid_sense_hz : float
        FE frequencies with the body's cells 1000 × stiffer [Hz] (the elastic FE values
        when the geometry has no body).
    dofs : int
        Degrees of freedom of the finest FE model.
    """

    name: str
    slenderness: float
    exact_drive_hz: float
    exact_sense_hz: float
    fe_drive_hz: float
    fe_sense_hz: float
    fe_error_drive_hz: float
    fe_error_sense_hz: float
    rigid_drive_hz: float
    rigid_sense_hz: float
    dofs: int

    def relative(self, axis: str, which: str = "fe") -> float:
        """(f_FE − f_1D)/f_1D of ``axis`` for the elastic (``"fe"``) or stiff (``"rigid"``)
        body."""
        ref = self.exact_drive_hz if axis == "drive" else self.exact_sense_hz
        return getattr(self, f"{which}_{axis}_hz") / ref - 1.0


def _keys(devices: list[Device], level: int, poisson: float, pull_in_level: int
          ) -> tuple[str, str]:
    """(cache key, portable key): the portable one leaves out the scikit-fem version."""
    import skfem

    h = hashlib.sha256()
    pkg = Path(__file__).parents[1]
    one_d = [pkg / f for f in ("structure/modes.py", "structure/equilibrium.py",
                               "statics/deflection.py", "structure/groups.py")]
    for src in [*sorted(Path(__file__).parent.glob("*.py")), *one_d]:
        h.update(src.read_bytes())
    h.update(f"|{level}|{poisson!r}|".encode())
    for d in devices:
        h.update(d.model_dump_json().encode())
    portable = h.hexdigest()[:24]
    full = hashlib.sha256(f"{portable}|skfem={getattr(skfem, '__version__', '?')}".encode())
    return f"{full.hexdigest()[:24]}_{pull_in_level}", f"{portable}_{pull_in_level}"


def seed_path(devices: list[Device], level: int = 1, poisson: float = 0.22,
              pull_in_level: int = 0) -> Path:
    """Where the shipped comparison of these arguments (of :func:`compare_geometries`) is.

    Parameters
    ----------
    devices : list of Device
        The geometries.
    level, poisson, pull_in_level
        As for :func:`compare_geometries`.

    Returns
    -------
    pathlib.Path
        ``SEED_DIRECTORY / "fem_compare_{portable key}.json"`` (it may not exist).
    """
    return SEED_DIRECTORY / f"fem_compare_{_keys(devices, level, poisson, pull_in_level)[1]}.json"


def _read(path: Path, key: str) -> tuple[list[GeometryComparison], dict] | None:
    try:
        doc = json.loads(path.read_text())
        if doc.get("key") == key:
            return [GeometryComparison(**r) for r in doc["rows"]], doc["pull_in"]
    except (OSError, ValueError, TypeError, KeyError):
        pass
    return None


def _compute_all(devices: list[Device], level: int, poisson: float, pull_in_level: int
                 ) -> tuple[list[GeometryComparison], dict]:
    from beamgyro.statics import pull_in

    rows = [_compute(d, level, poisson) for d in devices]
    dev = devices[0]
    pins = {}
    for axis in ("drive", "sense"):
        base = FemStaticOptions(MeshOptions(level=pull_in_level), MaterialOptions(
            poisson_ratio=poisson))
        local = fem_pull_in(dev, axis, base)[0]
        lumped = fem_pull_in(dev, axis, FemStaticOptions(
            base.mesh, base.material, gap="lumped"))[0]
        pins[axis] = {"fe_local_v": local, "fe_lumped_v": lumped,
                      "exact_v": pull_in(dev, axis).voltage_v}
    return rows, pins


def _document(key: str, rows: list[GeometryComparison], pins: dict) -> str:
    return json.dumps({"key": key, "rows": [r.__dict__ for r in rows], "pull_in": pins},
                      allow_nan=True)


def build_seed(devices: list[Device] | None = None, level: int = 1, poisson: float = 0.22,
               pull_in_level: int = 0) -> Path:
    """Compute a comparison afresh and write it to :data:`SEED_DIRECTORY` (a release step).

    Parameters
    ----------
    devices : list of Device, optional
        The geometries (default: :func:`default_variants` of the thesis device, what the
        report of the built-in device compares).
    level, poisson, pull_in_level
        As for :func:`compare_geometries`.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    from beamgyro._core.files import atomic_write

    devices = default_variants(Device.thesis()) if devices is None else devices
    portable = _keys(devices, level, poisson, pull_in_level)[1]
    rows, pins = _compute_all(devices, level, poisson, pull_in_level)
    path = SEED_DIRECTORY / f"fem_compare_{portable}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, _document(portable, rows, pins) + "\n")
    return path


def _compute(dev: Device, level: int, poisson: float) -> GeometryComparison:
    mat = MaterialOptions(poisson_ratio=poisson)
    opts = ModalOptions(MeshOptions(level=level, body=dev.body is not None), mat, count=2)
    coarse = fem_modes(dev, opts.at_level(level - 1))
    fine = fem_modes(dev, opts)
    est = estimate_from([coarse, fine])
    if dev.body is not None:
        stiff = fem_modes(dev, ModalOptions(opts.mesh, MaterialOptions(
            poisson_ratio=poisson, body_stiffness_factor=RIGID_FACTOR), count=2))
        rd, rs = stiff.drive_frequency_hz, stiff.sense_frequency_hz
    else:
        rd, rs = fine.drive_frequency_hz, fine.sense_frequency_hz
    b = dev.beam
    return GeometryComparison(
        dev.name, b.length / max(b.width, b.thickness), fine.exact_1d_drive_hz,
        fine.exact_1d_sense_hz, fine.drive_frequency_hz, fine.sense_frequency_hz,
        est.drive_error_hz, est.sense_error_hz, rd, rs, fine.dofs)


def compare_geometries(devices: list[Device], level: int = 1, poisson: float = 0.22,
                       pull_in_level: int = 0) -> tuple[list[GeometryComparison], dict]:
    """Comparison rows for ``devices`` and the pull-in voltages of the first one.

    The pull-in voltages are ``{"fe_local_v", "fe_lumped_v", "exact_v"}`` per axis; all the
    numbers come from the disk cache when there, else from the shipped seed
    (:data:`SEED_DIRECTORY`) when it holds them.

    Parameters
    ----------
    devices : list of Device
        The geometries to compare (e.g. :func:`default_variants`); the first one also gets
        the pull-in comparison.
    level : int, optional
        FE refinement level of the frequencies (the error estimate uses levels
        ``level - 1`` and ``level``).
    poisson : float, optional
        Poisson ratio of the isotropic FE material.
    pull_in_level : int, optional
        FE refinement level of the static pull-in computations.

    Returns
    -------
    rows : list of GeometryComparison
        One row per device, in the order of ``devices``.
    pull_in : dict
        ``{axis: {"fe_local_v", "fe_lumped_v", "exact_v"}}`` for ``"drive"`` and ``"sense"``:
        the FE pull-in voltage with the local and the lumped gap and the 1D exact one [V].
    """
    from beamgyro._core.codecache import cache_directory, enabled
    from beamgyro._core.files import atomic_write

    key, portable = _keys(devices, level, poisson, pull_in_level)
    path = cache_directory() / f"fem_compare_{key}.json"
    if enabled():
        for where, name in ((path, key), (SEED_DIRECTORY / f"fem_compare_{portable}.json",
                                          portable)):
            hit = _read(where, name)
            if hit is not None:
                return hit
    rows, pins = _compute_all(devices, level, poisson, pull_in_level)
    if enabled():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)  # a fresh home has no cache folder
            atomic_write(path, _document(key, rows, pins))
        except OSError:  # a read-only cache directory just means no caching
            pass
    return rows, pins


def trust_limit(rows: list[GeometryComparison], tolerance: float = 0.01) -> str:
    """One sentence on where the 1D model is within ``tolerance`` of FE."""
    bad = [r for r in rows if max(abs(r.relative("drive")), abs(r.relative("sense")))
           > tolerance]
    if not bad:
        return (f"All geometries agree within {100 * tolerance:g} %: the 1D model is "
                "trustworthy for them.")
    worst = max(bad, key=lambda r: max(abs(r.relative("drive")), abs(r.relative("sense"))))
    dev = max(abs(worst.relative("drive")), abs(worst.relative("sense")))
    return (f"The 1D model is off by more than {100 * tolerance:g} % for "
            f"{', '.join(r.name for r in bad)} (worst {100 * dev:.2g} %, L/max(a, b) = "
            f"{worst.slenderness:.3g}).") if math.isfinite(dev) else "FE comparison failed."
