"""phongfit from Python: fit Phong / Blinn-Phong materials to samples held in NumPy arrays.

    import phongfit
    samples = phongfit.synth(scene, material, 100000, noise=0.01)   # dict of arrays
    result = phongfit.fit(scene, samples)                            # material.json as a dict
    varying = phongfit.fit_varying("scene.json", vary="kd")          # its maps as arrays

Scenes and materials are dicts with the keys of scene.json and material.json (README.md), or
paths to such files. Samples are a dict of 1-D arrays named like samples.csv's columns (light, px,
py, pz, nx, ny, nz, r, g, b; optional vx, vy, vz, weight), or a structured array with those
fields. float64 columns (any stride: a structured array's fields too) and int32 / int64 light
indices are read in place by the library, never copied; other numeric dtypes are converted once.
Errors in the input raise phongfit.InputError, a ValueError, with the message the command line
prints. See docs/python.md.
"""

import os
from collections.abc import Mapping

import numpy as np

from . import _phongfit
from ._phongfit import InputError

InputError.__module__ = "phongfit"  # shown as phongfit.InputError in tracebacks

__all__ = ["fit", "fit_varying", "synth", "render", "load_samples", "InputError", "COLUMNS"]

# samples.csv's columns: the required ones, then the optional ones.
REQUIRED_COLUMNS = ("light", "px", "py", "pz", "nx", "ny", "nz", "r", "g", "b")
COLUMNS = REQUIRED_COLUMNS + ("vx", "vy", "vz", "weight")


def _path_or_none(value):
    """The path `value` names (str or os.PathLike), or None where it is a dict."""
    if isinstance(value, (str, os.PathLike)):
        return os.fspath(value)
    if isinstance(value, Mapping):
        return None
    raise TypeError(f"expected a dict or a path, got {type(value).__name__}")


def _columns(samples):
    """`samples` as a dict name -> 1-D array that the library reads in place: float64 (light
    int32 or int64) as given, anything else numeric converted once. Raises InputError naming the
    column for an unknown name, a wrong shape, a non-numeric dtype, a light index that is not an
    integer, or columns of different lengths."""
    if isinstance(samples, np.ndarray) and samples.dtype.names is not None:
        if samples.ndim != 1:
            raise InputError(f"samples: expected a 1-D structured array, got shape {samples.shape}")
        items = [(name, samples[name]) for name in samples.dtype.names]
    elif isinstance(samples, Mapping):
        items = list(samples.items())
    else:
        raise InputError(
            "samples: expected a dict of 1-D arrays or a structured array, got "
            f"{type(samples).__name__}")
    out = {}
    length_of = None
    for name, value in items:
        if not isinstance(name, str) or name not in COLUMNS:
            raise InputError(f"samples: unknown column {name!r} (known: {', '.join(COLUMNS)})")
        array = np.asarray(value)  # an array stays itself: no copy
        if array.ndim != 1:
            raise InputError(f"samples[{name!r}]: expected a 1-D array, got shape {array.shape}")
        if array.dtype.kind not in "iuf":
            raise InputError(f"samples[{name!r}]: expected numbers, got dtype {array.dtype}")
        if length_of is None:
            length_of = (name, len(array))
        elif len(array) != length_of[1]:
            raise InputError(
                f"samples[{name!r}]: {len(array)} rows where samples[{length_of[0]!r}] has "
                f"{length_of[1]}")
        if name == "light" and array.dtype not in (np.int32, np.int64):
            # Any other integer or a float holding an integer, as int64; the library checks the
            # range against the scene's lights. Beyond 2**62 no value can be a light's index.
            bad = (array < 0) | (array > 2**62)
            if array.dtype.kind == "f":
                bad |= ~np.isfinite(array) | (np.floor(array) != array)
            if bad.any():
                row = int(np.argmax(bad))
                raise InputError(
                    f"samples: column 'light', row {row}: expected a light index, an integer "
                    f">= 0 (got {array[row]!r})")
            array = array.astype(np.int64)
        elif name != "light" and array.dtype != np.float64:
            array = array.astype(np.float64)  # the one conversion
        out[name] = array
    return out


def _scene_args(scene, base_dir):
    path = _path_or_none(scene)
    return (None if path is not None else scene), path, (
        None if base_dir is None else os.fspath(base_dir))


def _material_args(material):
    path = _path_or_none(material)
    return (None if path is not None else material), path


def _fix_values(fix):
    """fix as the library takes it: name -> list of floats (one, or three for ka, kd, ks)."""
    if fix is None:
        return {}
    if not isinstance(fix, Mapping):
        raise InputError(f"fix: expected a dict name -> value, got {type(fix).__name__}")
    out = {}
    for name, value in fix.items():
        values = np.atleast_1d(np.asarray(value))
        if values.ndim != 1 or values.dtype.kind not in "iuf":
            raise InputError(f"fix[{name!r}]: expected a number or three, got {value!r}")
        out[str(name)] = [float(x) for x in values]
    return out


def fit(scene, samples=None, *, base_dir=None, model="blinn-phong", fix=None, loss="none",
        loss_scale=0.0, threads=0):
    """Fits a material to `samples` seen in `scene`; returns what `phongfit fit` writes to
    material.json, as a dict (the "fit" block included: cost, rmse, iterations, seconds, usable,
    fixed, uncertainty, warnings, options, ...).

    scene: dict with scene.json's keys, or the path of a scene file.
    samples: dict of 1-D arrays (or a structured array) named like samples.csv's columns. None:
        the samples CSV the scene names, if any. An image scene's views are fitted too, after
        the samples (as `phongfit fit` does).
    base_dir: where the relative paths of a scene given as a dict resolve (its samples CSV, its
        images); default the working directory. A scene file's paths resolve against the file.
    model: "blinn-phong", "phong" or "normalized-blinn-phong".
    fix: parameters held, as --fix takes them: {"c": 1, "a": 0, "kd": [0.5, 0.4, 0.3],
        "ks.b": 0.2, "shininess": 40}.
    loss: "none", "huber" or "cauchy"; loss_scale: its scale (0: from the data).
    threads: threads of the fit (0: all cores); the result does not depend on it.

    The GIL is released while the library fits. Raises InputError (a ValueError) for bad input.
    """
    columns = None if samples is None else _columns(samples)
    scene_json, scene_path, base = _scene_args(scene, base_dir)
    return _phongfit.fit(scene_json, scene_path, base, columns, model, _fix_values(fix), loss,
                         float(loss_scale), int(threads))


def fit_varying(scene, *, vary="kd", map_size=0, shrink=0.0, model="blinn-phong", fix=None,
                threads=0, base_dir=None):
    """Fits a material that varies over the surface to an image scene's views, as
    `phongfit fit SCENE --vary VARY [--map-size N] -o material.json` does (docs/varying.md), and
    returns the dict it writes to material.json (the shared parameters, and "fit": cost, rmse,
    pixels, pixels_fitted, standard_errors, kd_over_pixels, uniform, images, warnings, ...), but
    with the maps themselves in "maps" in place of their file names: "kd" (and with vary
    "kd,ks" "ks") as (H, W, 3) float64 arrays, "kd_standard_error" (and "ks_standard_error")
    likewise, "fitted" an (H, W) uint8 array of bits (1: the data determined the kd, 2: the ks;
    0 keeps the shared values), and "space". Row 0 is the top row, as in the command line's
    OpenEXR maps, which hold the same values rounded to float32. Nothing is written.

    scene: an image scene (dict or path; no samples CSV), as for fit().
    vary: "kd" or "kd,ks" (or ["kd", "ks"]): the --vary list.
    map_size: 0, maps in the views' pixels (H x W the views' size; every view has the set's
        camera; "space": "pixels"); N > 0, maps in the surface's texture space, N x N texels
        (the geometry needs UVs; the views may have cameras of their own; "space": "uv").
    shrink: the --shrink weight, pseudo-samples pulling each pixel's kd (and ks) towards the
        shared material (docs/varying.md); 0, off.
    model, fix, threads: as for fit(). The fit is plain least squares (no loss argument).

    The GIL is released while the library loads the views and fits. Raises InputError (a
    ValueError) for bad input, with the command line's message naming the argument.
    """
    if isinstance(vary, (list, tuple)) and all(isinstance(name, str) for name in vary):
        vary = ",".join(vary)
    elif not isinstance(vary, str):
        raise InputError(f"vary: expected \"kd\" or \"kd,ks\", got {vary!r}")
    if isinstance(map_size, (bool, np.bool_)) or not isinstance(map_size, (int, np.integer)) or (
            map_size >= 2**31):
        raise InputError(f"map_size: expected 0 (maps in the views' pixels) or a number of "
                         f"texels, got {map_size!r}")
    if isinstance(shrink, (bool, np.bool_)) or not isinstance(shrink, (int, float, np.integer,
                                                                     np.floating)):
        raise InputError(f"shrink: expected a number of pseudo-samples >= 0, got {shrink!r}")
    scene_json, scene_path, base = _scene_args(scene, base_dir)
    return _phongfit.fit_varying(scene_json, scene_path, base, vary, int(map_size), float(shrink),
                                 model, _fix_values(fix), int(threads))


def synth(scene, material, n, *, noise=0.0, noise_mode="relative", seed=1, base_dir=None):
    """Draws `n` points on the scene's sphere, keeps those the viewer sees and their light lights,
    renders them with `material` and adds Gaussian noise (noise·value, or noise with
    noise_mode="absolute"): `phongfit synth` with the same arguments writes the same numbers.
    seed defaults to 1, as the command line's --seed. Returns a dict of arrays (light int32, the
    rest float64) that fit() and render() take."""
    scene_json, scene_path, base = _scene_args(scene, base_dir)
    material_json, material_path = _material_args(material)
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)) or n < 1:
        raise InputError(f"n: expected an integer >= 1, got {n!r}")
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not (
            0 <= seed < 2**64):
        raise InputError(f"seed: expected an integer from 0 to 2**64 - 1, got {seed!r}")
    return _phongfit.synth(scene_json, scene_path, base, material_json, material_path, int(n),
                           float(noise), noise_mode, int(seed))


def render(scene, material, samples, *, base_dir=None):
    """The material's prediction for each row of `samples` seen in `scene`, as an (n, 3) float64
    array (r, g, b), as `phongfit render` computes it. The samples' r, g, b are not needed.
    A material with "maps" (fit_varying's result) is refused: samples have no pixel."""
    columns = _columns(samples)
    # Shading needs no observed values; the view wants its columns, so zeros stand in for them.
    for name in ("r", "g", "b"):
        if name not in columns and "light" in columns:
            columns[name] = np.zeros(len(columns["light"]))
    scene_json, scene_path, base = _scene_args(scene, base_dir)
    material_json, material_path = _material_args(material)
    return _phongfit.render(scene_json, scene_path, base, material_json, material_path, columns)


def load_samples(scene, *, base_dir=None, threads=0):
    """The samples an image scene's views yield, as fit() takes them from the images: a dict of
    arrays named like samples.csv's columns, plus "view" (the view each row came from) and
    "pixel" (row·width + column). The rows are seen by the scene's images.camera, not its
    viewer; where the views have cameras of their own, each row by its view's (columns vx, vy,
    vz: the camera's centre)."""
    scene_json, scene_path, base = _scene_args(scene, base_dir)
    return _phongfit.load_samples(scene_json, scene_path, base, int(threads))
