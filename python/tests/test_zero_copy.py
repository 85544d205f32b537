"""float64 columns are read where they lie: the library reads each array's own buffer, and a fit
allocates no NumPy memory of the columns' size; other dtypes are converted once."""
import tracemalloc

import numpy as np

import phongfit
from phongfit import _phongfit


def address(array):
    return array.__array_interface__["data"][0], array.strides[0]


def test_the_library_reads_each_float64_columns_own_buffer(scene, material):
    samples = phongfit.synth(scene, material, 1000, seed=31)
    seen = _phongfit.view_addresses(phongfit._columns(samples))
    for name, column in samples.items():
        assert seen[name] == address(column), name


def test_a_structured_arrays_fields_are_read_in_place(scene, material):
    columns = phongfit.synth(scene, material, 1000, seed=32)
    records = np.zeros(len(columns["light"]),
                       dtype=[(name, "i8" if name == "light" else "f8") for name in columns])
    for name in columns:
        records[name] = columns[name]
    seen = _phongfit.view_addresses(phongfit._columns(records))
    base = records.__array_interface__["data"][0]
    for name in columns:
        assert seen[name] == (base + records.dtype.fields[name][1], records.itemsize), name


def test_strided_float64_is_read_in_place_and_float32_is_converted(scene, material):
    samples = phongfit.synth(scene, material, 1000, seed=33)
    wide = np.repeat(samples["r"], 2)[::2]  # a view with stride 16
    samples["r"] = wide
    samples["g"] = samples["g"].astype(np.float32)
    seen = _phongfit.view_addresses(phongfit._columns(samples))
    assert seen["r"] == address(wide)
    assert seen["g"] != address(samples["g"])  # a float64 copy
    assert seen["g"][1] == 8


def peak_numpy_bytes_during_fit(scene, samples):
    phongfit.fit(scene, samples, threads=1)  # warm: nothing first-call-only is counted
    tracemalloc.start()
    try:
        phongfit.fit(scene, samples, threads=1)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak


def test_a_fit_of_float64_columns_copies_none_of_them(scene, material):
    samples = phongfit.synth(scene, material, 200000, seed=34, noise=0.01)
    n = len(samples["light"])
    # NumPy reports its buffers to tracemalloc (the library's own memory is not Python's): a
    # copy of one column would be n·8 bytes.
    assert peak_numpy_bytes_during_fit(scene, samples) < n * 8 / 4
    # The check can fail: float32 columns are converted, one float64 copy each.
    as_float32 = {k: (v.astype(np.float32) if k != "light" else v) for k, v in samples.items()}
    assert peak_numpy_bytes_during_fit(scene, as_float32) >= 9 * n * 8
