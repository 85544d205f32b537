"""The module and the command line give the same numbers, to the last bit, on the same input."""
import json
import math

import numpy as np
import pytest

import phongfit
from conftest import compare, read_csv, run, write_csv


def cli_fit(binary, tmp_path, scene, samples, *flags):
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(json.dumps(scene))
    write_csv(tmp_path / "samples.csv", samples)
    out = tmp_path / "material.json"
    run(binary, "fit", scene_file, "--samples", tmp_path / "samples.csv", "-q", "-o", out, *flags)
    return json.loads(out.read_text())


@pytest.mark.parametrize("noise", [0.0, 0.02])
def test_fit_matches_the_command_line_bit_for_bit(binary, tmp_path, scene, material, noise):
    samples = phongfit.synth(scene, material, 20000, noise=noise, seed=11)
    module = phongfit.fit(scene, samples)
    cli = cli_fit(binary, tmp_path, scene, samples)
    compare(module, cli)
    assert module["fit"]["cost"].hex() == cli["fit"]["cost"].hex()  # the point of it


def test_fit_with_options_matches_the_command_line(binary, tmp_path, scene, material):
    samples = phongfit.synth(scene, material, 8000, noise=0.01, seed=12)
    samples["weight"] = np.linspace(0.5, 2.0, len(samples["light"]))
    module = phongfit.fit(scene, samples, model="phong", fix={"c": 0.05, "a": 0, "ka.b": 0.1},
                          loss="cauchy", loss_scale=0.003, threads=1)
    cli = cli_fit(binary, tmp_path, scene, samples, "--model", "phong", "--fix", "c=0.05",
                  "--fix", "a=0", "--fix", "ka.b=0.1", "--loss", "cauchy", "--loss-scale",
                  "0.003", "--threads", "1")
    compare(module, cli)


def test_unnormalised_normals_are_normalised_as_the_csv_reader_does(binary, tmp_path, scene,
                                                                   material):
    samples = phongfit.synth(scene, material, 4000, noise=0.01, seed=13)
    for name in ("nx", "ny", "nz"):
        samples[name] = samples[name] * 3.7
    compare(phongfit.fit(scene, samples), cli_fit(binary, tmp_path, scene, samples))


def test_synth_matches_the_command_line_bit_for_bit(binary, tmp_path, scene, material):
    scene_file, material_file = tmp_path / "scene.json", tmp_path / "material.json"
    scene_file.write_text(json.dumps(scene))
    material_file.write_text(json.dumps(material))
    for noise_mode in ("relative", "absolute"):
        out = tmp_path / f"{noise_mode}.csv"
        run(binary, "synth", "--scene", scene_file, "-m", material_file, "-n", 3000, "--noise",
            0.05, "--noise-mode", noise_mode, "--seed", 42, "-o", out)
        cli = read_csv(out)
        module = phongfit.synth(scene, material, 3000, noise=0.05, noise_mode=noise_mode,
                                seed=42)
        assert module.keys() == cli.keys()
        for name in module:
            assert module[name].tobytes() == cli[name].astype(module[name].dtype).tobytes(), name


def test_synth_default_seed_is_the_command_lines(binary, tmp_path, scene, material):
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    (tmp_path / "material.json").write_text(json.dumps(material))
    run(binary, "synth", "--scene", tmp_path / "scene.json", "-m", tmp_path / "material.json",
        "-n", 500, "--noise", 0.01, "-o", tmp_path / "s.csv")
    cli = read_csv(tmp_path / "s.csv")
    module = phongfit.synth(scene, material, 500, noise=0.01)
    assert module["r"].tobytes() == cli["r"].tobytes()


def test_render_matches_the_command_line_bit_for_bit(binary, tmp_path, scene, material):
    samples = phongfit.synth(scene, material, 3000, noise=0.01, seed=14)
    samples["nx"] = samples["nx"] * 2.0  # not unit: both normalise
    write_csv(tmp_path / "samples.csv", samples)
    scene["samples"] = "samples.csv"
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    (tmp_path / "material.json").write_text(json.dumps(material))
    run(binary, "render", "--scene", tmp_path / "scene.json", "-m", tmp_path / "material.json",
        "-o", tmp_path / "rendered.csv")
    cli = read_csv(tmp_path / "rendered.csv")
    module = phongfit.render(tmp_path / "scene.json", tmp_path / "material.json", samples)
    expected = np.column_stack([cli["r"], cli["g"], cli["b"]])
    assert module.tobytes() == np.ascontiguousarray(expected).tobytes()


def test_image_scene_matches_the_command_line(binary, tmp_path, repo):
    scene_file = repo / "data/images/scene.json"
    out = tmp_path / "images.json"
    run(binary, "fit", scene_file, "-q", "-o", out)
    cli = json.loads(out.read_text())
    from_path = phongfit.fit(scene_file)
    compare(from_path, cli)
    assert "images" in from_path["fit"]
    # The same scene as a dict: its views resolve against base_dir.
    scene = json.loads(scene_file.read_text())
    from_dict = phongfit.fit(scene, base_dir=repo / "data/images")
    compare(from_dict, cli)


def test_load_samples_gives_the_rows_the_fit_uses(repo):
    scene_file = repo / "data/images/scene.json"
    samples = phongfit.load_samples(scene_file)
    result = phongfit.fit(scene_file)
    n = len(samples["light"])
    assert n == result["fit"]["images"]["samples"]
    assert n == result["fit"]["samples"] + result["fit"]["dropped"]
    assert set(samples) == {"light", "px", "py", "pz", "nx", "ny", "nz", "r", "g", "b", "view",
                            "pixel"}
    assert all(len(column) == n for column in samples.values())
    norms = np.sqrt(samples["nx"] ** 2 + samples["ny"] ** 2 + samples["nz"] ** 2)
    np.testing.assert_allclose(norms, 1.0, rtol=1e-12)
    per_view = [view["samples"] for view in result["fit"]["images"]["per_view"]]
    assert np.bincount(samples["view"]).tolist() == per_view


def test_the_comparison_sees_one_unit_in_the_last_place():
    one = {"fit": {"cost": 1.0, "seconds": 0.5, "warnings": ["a"]}}
    compare(one, {"fit": {"cost": 1.0, "seconds": 0.7, "warnings": ["a"]}})  # seconds differ
    with pytest.raises(AssertionError):
        compare(one, {"fit": {"cost": math.nextafter(1.0, 2.0), "seconds": 0.5,
                              "warnings": ["a"]}})
    with pytest.raises(AssertionError):
        compare(one, {"fit": {"cost": 1.0, "seconds": 0.5, "warnings": ["a"], "extra": 1}})
