"""Every malformed input is a ValueError (phongfit.InputError) whose message names the field and
the value, as the command line's does."""
import json
import subprocess

import numpy as np
import pytest

import phongfit
from conftest import expect_error


@pytest.fixture()
def samples(scene, material):
    return phongfit.synth(scene, material, 200, seed=21)


def without(samples, name):
    return {key: value for key, value in samples.items() if key != name}


def test_missing_column(scene, samples):
    expect_error(lambda: phongfit.fit(scene, without(samples, "g")),
                 "samples: lacks the required column 'g'")
    expect_error(lambda: phongfit.fit(scene, without(samples, "light")),
                 "lacks the required column 'light'")


def test_ragged_lengths(scene, samples):
    samples["r"] = samples["r"][:-1]
    n = len(samples["light"])
    expect_error(lambda: phongfit.fit(scene, samples),
                 f"samples['r']: {n - 1} rows where samples['light'] has {n}")


@pytest.mark.parametrize("bad", [np.array(["0.5"]), np.array([b"x"]), np.array([None]),
                                 np.array([1 + 2j]), np.array([True])])
def test_non_numeric_dtypes(scene, samples, bad):
    samples["r"] = np.resize(bad, len(samples["light"]))
    expect_error(lambda: phongfit.fit(scene, samples), "samples['r']: expected numbers",
                 str(samples["r"].dtype))


def test_not_one_dimensional(scene, samples):
    samples["px"] = samples["px"].reshape(-1, 1)
    expect_error(lambda: phongfit.fit(scene, samples), "samples['px']: expected a 1-D array",
                 "shape")


@pytest.mark.parametrize("name,value,shown", [("px", np.nan, "nan"), ("b", np.inf, "inf"),
                                              ("vz", -np.inf, "-inf"), ("weight", np.nan, "nan")])
def test_non_finite_numbers(scene, samples, name, value, shown):
    n = len(samples["light"])
    if name == "vz":
        samples["vx"], samples["vy"], samples["vz"] = np.zeros(n), np.zeros(n), np.full(n, 5.0)
    if name == "weight":
        samples["weight"] = np.ones(n)
    samples[name] = samples[name].copy()
    samples[name][7] = value
    expect_error(lambda: phongfit.fit(scene, samples),
                 f"samples: column '{name}', row 7: expected a finite number (got {shown})")


def test_light_out_of_range_or_not_an_integer(scene, samples):
    samples["light"] = samples["light"].copy()
    samples["light"][3] = 2
    expect_error(lambda: phongfit.fit(scene, samples), "column 'light', row 3",
                 "expected a light index from 0 to 1", "(got 2)")
    samples["light"][3] = -1
    expect_error(lambda: phongfit.fit(scene, samples), "row 3", "(got -1)")
    floats = samples["light"].astype(np.float64)
    floats[3] = 0.5
    samples["light"] = floats
    expect_error(lambda: phongfit.fit(scene, samples), "column 'light', row 3",
                 "expected a light index, an integer >= 0 (got 0.5)")


def test_normal_that_cannot_be_normalised(scene, samples):
    for name in ("nx", "ny", "nz"):
        samples[name] = samples[name].copy()
        samples[name][5] = 0.0
    expect_error(lambda: phongfit.fit(scene, samples),
                 "samples: row 5: normal (0, 0, 0) cannot be normalised")


def test_negative_weight(scene, samples):
    samples["weight"] = np.ones(len(samples["light"]))
    samples["weight"][2] = -0.5
    expect_error(lambda: phongfit.fit(scene, samples),
                 "column 'weight', row 2: expected a non-negative weight (got -0.5)")


def test_part_of_the_viewer(scene, samples):
    samples["vx"] = np.zeros(len(samples["light"]))
    expect_error(lambda: phongfit.fit(scene, samples), "some but not all of the columns vx, vy, vz")


def test_unknown_column_and_wrong_container(scene, samples):
    samples["roughness"] = samples["r"]
    expect_error(lambda: phongfit.fit(scene, samples), "samples: unknown column 'roughness'")
    expect_error(lambda: phongfit.fit(scene, [1, 2, 3]), "samples: expected a dict")
    records = np.zeros(3, dtype=[("light", "i4"), ("colour", "f8")])
    expect_error(lambda: phongfit.fit(scene, records), "unknown column 'colour'")


def test_no_rows(scene, samples):
    empty = {name: column[:0] for name, column in samples.items()}
    expect_error(lambda: phongfit.fit(scene, empty), "samples: no samples")


def test_bad_scene(scene, samples):
    scene["lites"] = scene.pop("lights")
    expect_error(lambda: phongfit.fit(scene, samples), "scene", "lites")
    scene["lights"] = scene.pop("lites")
    scene["lights"][0]["position"] = [2, 3, 4, 2]
    expect_error(lambda: phongfit.fit(scene, samples), "scene: lights[0].position", "2")
    scene["lights"][0]["position"] = [2, 3, float("nan"), 1]
    expect_error(lambda: phongfit.fit(scene, samples), "scene: lights[0].position")
    scene["lights"][0]["position"] = [2, 3, 4, object()]
    expect_error(lambda: phongfit.fit(scene, samples), "scene: lights[0].position[3]",
                 "expected a JSON value")


def test_a_dict_that_contains_itself_or_nests_too_deep(scene, material, samples):
    # Refused as a file nested deeper than 64 levels is: the conversion recursed until the
    # interpreter's stack overflowed (SIGSEGV).
    diffuse = scene["lights"][0]["diffuse"]
    scene["lights"][0]["diffuse"] = scene
    expect_error(lambda: phongfit.fit(scene, samples),
                 "scene: lights[0].diffuse.lights[0].diffuse", "nested deeper than 64 levels")
    scene["lights"][0]["diffuse"] = diffuse
    deep = [1.0]
    for _ in range(100000):
        deep = [deep]
    material["kd"] = deep
    expect_error(lambda: phongfit.synth(scene, material, 10),
                 "material: kd[0][0][0]", "nested deeper than 64 levels")


def test_bad_scene_file(tmp_path, samples):
    expect_error(lambda: phongfit.fit(tmp_path / "missing.json", samples), "missing.json")
    (tmp_path / "scene.json").write_text('{"lights": [{"position": [0, 0, 1, 0]}], "x": 1}')
    expect_error(lambda: phongfit.fit(tmp_path / "scene.json", samples), "scene.json", "x")
    expect_error(lambda: phongfit.fit(tmp_path / "scene.json", samples, base_dir=tmp_path),
                 "base_dir: only for a scene given as a dict")


def test_scene_without_samples_or_images(scene):
    expect_error(lambda: phongfit.fit(scene), "the scene names neither samples nor images")


def test_bad_options(scene, samples):
    expect_error(lambda: phongfit.fit(scene, samples, model="cook-torrance"),
                 "model: unknown model 'cook-torrance'", "blinn-phong")
    expect_error(lambda: phongfit.fit(scene, samples, loss="l1"), "loss:", "'l1'")
    expect_error(lambda: phongfit.fit(scene, samples, loss_scale=-1), "loss_scale", "-1")
    expect_error(lambda: phongfit.fit(scene, samples, threads=-2), "num_threads", "-2")


def test_bad_holds(scene, samples):
    expect_error(lambda: phongfit.fit(scene, samples, fix={"roughness": 1}),
                 "fix['roughness']: unknown parameter 'roughness'")
    expect_error(lambda: phongfit.fit(scene, samples, fix={"kd": [1, 2]}),
                 "fix['kd']: give one value or three")
    expect_error(lambda: phongfit.fit(scene, samples, fix={"kd": 0.5, "kd.r": 0.6}),
                 "fix['kd.r']: kd.r is already held at 0.5")
    expect_error(lambda: phongfit.fit(scene, samples, fix={"ks.g": -1}), "ks.g", "-1",
                 "must be >= 0")
    expect_error(lambda: phongfit.fit(scene, samples, fix={"s": "forty"}), "fix['s']", "forty")


def test_bad_material_and_synth_options(scene, material):
    material["shininess"] = -3
    expect_error(lambda: phongfit.synth(scene, material, 10), "material: shininess", "-3")
    material["shininess"] = 40
    material["colour"] = [1, 1, 1]
    expect_error(lambda: phongfit.synth(scene, material, 10), "material", "colour")
    del material["colour"]
    expect_error(lambda: phongfit.synth(scene, material, 0), "n: expected an integer >= 1")
    expect_error(lambda: phongfit.synth(scene, material, 10, noise=-1), "noise", "-1")
    expect_error(lambda: phongfit.synth(scene, material, 10, noise_mode="gaussian"),
                 "noise_mode", "gaussian")
    expect_error(lambda: phongfit.synth(scene, material, 10, seed=-1), "seed", "-1")
    del scene["geometry"]
    expect_error(lambda: phongfit.synth(scene, material, 10), "sphere")


def test_render_of_a_point_at_its_light(scene, material, samples):
    samples["px"], samples["py"], samples["pz"] = (samples[k].copy() for k in ("px", "py", "pz"))
    samples["light"] = np.zeros(len(samples["light"]), dtype=np.int32)
    samples["px"][4], samples["py"][4], samples["pz"][4] = 2.0, 3.0, 4.0  # light 0's position
    expect_error(lambda: phongfit.render(scene, material, samples),
                 "samples: row 4: its point coincides with its light or the viewer")


def test_image_scene_with_a_missing_view(repo, tmp_path):
    scene = json.loads((repo / "data/images/scene.json").read_text())
    scene["images"]["views"][2]["file"] = "nonexistent.png"
    expect_error(lambda: phongfit.fit(scene, base_dir=repo / "data/images"),
                 "images.views[2].file", "nonexistent.png")
    expect_error(lambda: phongfit.load_samples(scene, base_dir=repo / "data/images"),
                 "nonexistent.png")


def test_load_samples_of_a_scene_without_images(scene):
    expect_error(lambda: phongfit.load_samples(scene), "no images block")


def test_predictions_beyond_a_double_raise_as_the_command_line_refuses(binary, tmp_path, scene,
                                                                        material, samples):
    """A prediction past a double's range (lights near 1e308) raises rather than coming back as
    inf (issue 31, item 15), with the message `phongfit synth` gives for it."""
    bright = json.loads(json.dumps(scene))
    bright["ambient"] = [1.7e308] * 3
    for light in bright["lights"]:
        light["diffuse"] = light["specular"] = [1.7e308] * 3
    material.update(ka=[1, 1, 1], kd=[1, 1, 1],
                    attenuation={"constant": 1, "linear": 0, "quadratic": 0})
    expect_error(lambda: phongfit.render(bright, material, samples), "render: sample ", "is inf",
                 "are the material's or the lights' values too large?")
    message = expect_error(lambda: phongfit.synth(bright, material, 10, seed=3), "synth: sample ",
                           "is inf", "are the material's or the lights' values too large?")
    (tmp_path / "scene.json").write_text(json.dumps(bright))
    (tmp_path / "material.json").write_text(json.dumps(material))
    run = subprocess.run([binary, "synth", "--scene", tmp_path / "scene.json", "-m",
                          tmp_path / "material.json", "-n", "10", "--seed", "3", "-o",
                          tmp_path / "out.csv"], capture_output=True, text=True)
    assert run.returncode == 2, run.stderr
    # The same sample and words; the command line names the file it did not write.
    assert "out.csv: not written: " + message.removeprefix("synth: ") in run.stderr, (
        message, run.stderr)
    assert not (tmp_path / "out.csv").exists()
