"""synth -> fit recovers the material it rendered."""
import numpy as np

import phongfit

PARAMETERS = [("ka", i) for i in range(3)] + [("kd", i) for i in range(3)] + [
    ("ks", i) for i in range(3)] + [("shininess", None)] + [
    ("attenuation", k) for k in ("constant", "linear", "quadratic")]


def value(material, key, index):
    return material[key] if index is None else material[key][index]


def assert_same_fit(a, b):
    """The same result but for the time it took."""
    a["fit"].pop("seconds")
    b["fit"].pop("seconds")
    assert a == b


def test_noise_free_round_trip_to_1e_6(scene, material):
    samples = phongfit.synth(scene, material, 20000, seed=3)
    result = phongfit.fit(scene, samples)
    assert result["fit"]["usable"], result["fit"]["warnings"]
    assert result["fit"]["samples"] == len(samples["light"])
    for key, index in PARAMETERS:
        truth, fitted = value(material, key, index), value(result, key, index)
        assert abs(fitted - truth) <= 1e-6 * abs(truth), (key, index, truth, fitted)


def test_round_trip_from_a_structured_array(scene, material):
    columns = phongfit.synth(scene, material, 5000, seed=4)
    records = np.zeros(len(columns["light"]),
                       dtype=[(name, "i4" if name == "light" else "f8") for name in columns])
    for name, column in columns.items():
        records[name] = column
    assert_same_fit(phongfit.fit(scene, records), phongfit.fit(scene, columns))


def test_other_dtypes_are_converted_once_and_fit_the_same(scene, material):
    columns = phongfit.synth(scene, material, 5000, seed=5)
    as_float64 = phongfit.fit(scene, columns)
    # float64 values held as lists and an int64 light column: the same numbers, the same fit.
    converted = {name: (column.astype(np.int64) if name == "light" else column.tolist())
                 for name, column in columns.items()}
    converted["b"] = columns["b"].astype(">f8")  # big-endian: converted to native
    converted["light"] = columns["light"].astype(np.uint8)
    assert_same_fit(phongfit.fit(scene, converted), as_float64)


def test_weights_and_per_row_viewer(scene, material):
    samples = phongfit.synth(scene, material, 5000, seed=6)
    n = len(samples["light"])
    samples["weight"] = np.ones(n)
    samples["weight"][::7] = 0.0  # dropped
    samples["vx"], samples["vy"], samples["vz"] = np.zeros(n), np.zeros(n), np.full(n, 5.0)
    result = phongfit.fit(scene, samples)
    assert result["fit"]["dropped"] == len(samples["weight"][::7])
    assert abs(result["shininess"] - material["shininess"]) <= 1e-6 * material["shininess"]


def test_render_reproduces_synth_without_noise(scene, material):
    samples = phongfit.synth(scene, material, 2000, seed=7)
    predicted = phongfit.render(scene, material, samples)
    assert predicted.shape == (len(samples["light"]), 3)
    observed = np.column_stack([samples["r"], samples["g"], samples["b"]])
    # Not bit for bit: render normalises the (unit) normals again, as `phongfit render` does
    # when it reads them back (test_cli_parity holds the two to the bit).
    np.testing.assert_allclose(predicted, observed, rtol=1e-14, atol=0)


def test_fix_holds_a_parameter(scene, material):
    samples = phongfit.synth(scene, material, 5000, seed=8)
    result = phongfit.fit(scene, samples, fix={"s": 40, "kd": [0.6, 0.4, 0.3]})
    assert result["shininess"] == 40.0
    assert result["kd"] == [0.6, 0.4, 0.3]
    assert "shininess" in result["fit"]["fixed"] and "kd.g" in result["fit"]["fixed"]
    assert result["fit"]["options"]["fix"]["kd.r"] == 0.6


def test_phong_model_and_robust_loss(scene, material):
    material["model"] = "phong"
    samples = phongfit.synth(scene, material, 5000, seed=9, noise=0.01)
    result = phongfit.fit(scene, samples, model="phong", loss="huber", threads=1)
    assert result["model"] == "phong"
    assert result["fit"]["options"]["loss"] == "huber"
    assert result["fit"]["options"]["threads"] == 1
    assert abs(result["shininess"] - 40.0) < 4.0


def test_the_gil_is_released_during_a_fit(scene, material):
    import threading
    import time
    samples = phongfit.synth(scene, material, 300000, seed=10, noise=0.01)
    span = []

    def fit():
        start = time.perf_counter()
        phongfit.fit(scene, samples, threads=1)
        span.extend([start, time.perf_counter()])

    thread = threading.Thread(target=fit)
    ticks = []
    thread.start()
    while thread.is_alive():
        ticks.append(time.perf_counter())  # runs only while the fit does not hold the GIL
    thread.join()
    start, end = span
    middle = [t for t in ticks if start + 0.25 * (end - start) < t < end - 0.25 * (end - start)]
    assert len(middle) > 1000, (len(middle), len(ticks), end - start)
