"""fit_varying: the command line's `fit --vary` without the files, the same numbers to the bit
(its maps to the last bit of the float32 the OpenEXR files hold), in the views' pixels and in a
mesh's texture space; bad arguments raise the command line's messages, naming the argument."""
import json
import math
import subprocess

import numpy as np
import pytest

import phongfit
from phongfit import _phongfit
from conftest import compare, expect_error, run

MAPS = ("kd", "kd_standard_error", "ks", "ks_standard_error")
# One value per pixel, (height, width); the OpenEXR file holds it in every channel.
SCALAR_MAPS = ("shininess", "shininess_standard_error")


def cli_fit_varying(binary, tmp_path, scene_file, *flags):
    """`phongfit fit SCENE --vary … -o m.json` as a dict, with its maps' files read."""
    out = tmp_path / "m.json"
    assert run(binary, "fit", scene_file, "-q", "-o", out, *flags) == 0
    cli = json.loads(out.read_text())
    images = {name: _phongfit.read_image(str(tmp_path / file))
              for name, file in cli["maps"].items() if name != "space"}
    return cli, images


def compare_with_the_command_line(module, cli, images):
    """The dict but "maps" as compare() holds it (the bits, the seconds aside); every map as the
    float32 the command line stored, bit for bit; the same maps, and "space"."""
    module = dict(module)
    maps = module.pop("maps")
    cli = dict(cli)
    cli_maps = cli.pop("maps")
    compare(module, cli)
    assert maps["space"] == cli_maps.get("space", "pixels")
    # The module gives the maps, not their 8-bit previews.
    assert set(maps) == {name for name in cli_maps if not name.endswith("_preview")} | {"space"}
    for name in MAPS:
        if name in maps:
            assert maps[name].dtype == np.float64 and maps[name].ndim == 3
            assert maps[name].astype(np.float32).tobytes() == images[name].tobytes(), name
    for name in SCALAR_MAPS:
        if name in maps:
            assert maps[name].dtype == np.float64 and maps[name].ndim == 2
            for c in range(3):
                assert np.array_equal(maps[name].astype(np.float32), images[name][..., c]), name
    fitted = images["fitted"]  # the bits as a number, in all three channels
    assert maps["fitted"].dtype == np.uint8 and maps["fitted"].shape == fitted.shape[:2]
    for c in range(3):
        assert np.array_equal(maps["fitted"].astype(np.float32), fitted[..., c])


@pytest.mark.parametrize("vary", ["kd", "kd,ks", "kd,ks,shininess"])
def test_pixel_maps_match_the_command_line_bit_for_bit(binary, tmp_path, repo, vary):
    scene_file = repo / "data/images/scene.json"
    cli, images = cli_fit_varying(binary, tmp_path, scene_file, "--vary", vary)
    module = phongfit.fit_varying(scene_file, vary=vary)
    compare_with_the_command_line(module, cli, images)
    assert module["maps"]["space"] == "pixels"
    assert module["maps"]["kd"].shape == (64, 64, 3)  # the views' size
    assert module["fit"]["varying"] == vary.split(",")
    # The same scene as a dict, its views resolved against base_dir.
    scene = json.loads(scene_file.read_text())
    from_dict = phongfit.fit_varying(scene, vary=vary, base_dir=repo / "data/images")
    compare_with_the_command_line(from_dict, cli, images)


def test_shrinkage_matches_the_command_line(binary, tmp_path, repo):
    scene_file = repo / "data/images/scene.json"
    cli, images = cli_fit_varying(binary, tmp_path, scene_file, "--vary", "kd", "--shrink", "2")
    module = phongfit.fit_varying(scene_file, vary="kd", shrink=2)
    compare_with_the_command_line(module, cli, images)
    assert module["fit"]["shrinkage"]["weight"] == 2
    # Shrinkage changes the maps, not the shared material.
    plain = phongfit.fit_varying(scene_file, vary="kd")
    assert not np.array_equal(plain["maps"]["kd"], module["maps"]["kd"])
    assert plain["shininess"] == module["shininess"]
    for bad in (-1.0, math.nan, math.inf):
        expect_error(lambda: phongfit.fit_varying(scene_file, shrink=bad), "shrink: expected a "
                     "number of pseudo-samples >= 0")
    expect_error(lambda: phongfit.fit_varying(scene_file, shrink="1"), "shrink")


def test_the_pixel_maps_are_the_load_samples_pixels(repo):
    # Row·width + column, as load_samples numbers the pixels: a sample's pixel is fitted, and
    # every fitted pixel has samples.
    scene_file = repo / "data/images/scene.json"
    result = phongfit.fit_varying(scene_file)
    samples = phongfit.load_samples(scene_file)
    fitted = result["maps"]["fitted"].reshape(-1)
    seen = np.zeros_like(fitted, dtype=bool)
    seen[samples["pixel"]] = True
    assert np.array_equal(fitted != 0, seen)
    assert int(seen.sum()) == result["fit"]["pixels_fitted"] == result["fit"]["pixels"]
    # Unseen pixels keep the shared kd (the material's: the mean of the fitted pixels'), with no
    # standard error.
    assert (~seen).sum() > 0
    assert np.all(result["maps"]["kd"].reshape(-1, 3)[~seen] == result["kd"])
    assert np.all(result["maps"]["kd_standard_error"].reshape(-1, 3)[~seen] == 0)


def test_kd_and_ks_give_ks_maps(repo):
    scene_file = repo / "data/images/scene.json"
    result = phongfit.fit_varying(scene_file, vary="kd,ks")
    maps = result["maps"]
    assert {"ks", "ks_standard_error"} <= set(maps)
    assert maps["ks"].shape == maps["kd"].shape == maps["ks_standard_error"].shape
    own_ks = (maps["fitted"] & 2) != 0
    assert 0 < own_ks.sum() == result["fit"]["pixels_fitted_ks"]
    assert set(np.unique(maps["fitted"])) <= {0, 1, 3}
    # Pixels without ks of their own hold the shared ks, with no standard error.
    assert np.all(maps["ks"][~own_ks] == result["ks"])
    assert np.all(maps["ks_standard_error"][~own_ks] == 0)
    assert np.all(maps["ks_standard_error"][own_ks] > 0)
    # vary as a list is the same fit.
    as_list = phongfit.fit_varying(scene_file, vary=["kd", "ks"])
    assert np.array_equal(as_list["maps"]["ks"], maps["ks"])
    # kd alone has no ks map.
    assert "ks" not in phongfit.fit_varying(scene_file)["maps"]


def test_kd_ks_and_shininess_give_shininess_maps(repo):
    scene_file = repo / "data/images/scene.json"
    result = phongfit.fit_varying(scene_file, vary="kd,ks,shininess")
    maps = result["maps"]
    assert maps["shininess"].shape == maps["shininess_standard_error"].shape == (64, 64)
    own_s = (maps["fitted"] & 4) != 0
    # The bundled scene's 6 views show no pixel's lobe in 4 samples: every pixel keeps the shared
    # s, and the fit says so (the round trips with pixels of their own s are the C++ tests').
    assert own_s.sum() == result["fit"]["pixels_fitted_shininess"] == 0
    assert any("keep the shared shininess" in w for w in result["fit"]["warnings"])
    assert set(np.unique(maps["fitted"])) <= {0, 1, 3, 7}
    # Pixels without s of their own hold the shared s, with no standard error.
    assert np.all(maps["shininess"][~own_s] == result["shininess"])
    assert np.all(maps["shininess_standard_error"][~own_s] == 0)
    assert "shininess" not in phongfit.fit_varying(scene_file, vary="kd,ks")["maps"]


def cli_error(binary, *args):
    """The command line's message for an input error (exit 2)."""
    done = subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True)
    assert done.returncode == 2, done.stderr
    prefix = "phongfit: error: "
    assert done.stderr.startswith(prefix), done.stderr
    return done.stderr[len(prefix):].strip()


@pytest.mark.parametrize("vary", ["shininess", "ks", "ka", "kd,roughness"])
def test_bad_vary_is_the_command_lines_message(binary, tmp_path, repo, vary):
    scene_file = repo / "data/images/scene.json"
    message = expect_error(lambda: phongfit.fit_varying(scene_file, vary=vary), "vary: ")
    cli = cli_error(binary, "fit", scene_file, "--vary", vary, "-o", tmp_path / "m.json")
    assert message == cli.replace("--vary: ", "vary: ", 1)
    assert not (tmp_path / "m.json").exists()


def test_bad_map_size(repo):
    scene_file = repo / "data/images/scene.json"
    # The library's words (on the command line CLI11's range check says it first).
    for bad in (-1, 16385):
        assert expect_error(lambda: phongfit.fit_varying(scene_file, map_size=bad)) == (
            "map size: expected 0 (maps in the views' pixels) or a number of texels from 1 to "
            f"16384, got {bad}")
    for bad in (2.5, "8", True, 2**40):
        expect_error(lambda: phongfit.fit_varying(scene_file, map_size=bad), "map_size",
                     repr(bad))
    # A sphere gives no texture coordinates.
    expect_error(lambda: phongfit.fit_varying(scene_file, map_size=8),
                 "scene.json: images.geometry: texture-space maps (--map-size) need each pixel's "
                 "texture coordinate")


def test_scene_without_images(binary, tmp_path, repo, scene):
    # A path: the command line's message to the letter.
    scene_file = repo / "data/example/scene.json"
    message = expect_error(lambda: phongfit.fit_varying(scene_file), "images")
    assert message == cli_error(binary, "fit", scene_file, "--vary", "kd", "-o",
                                tmp_path / "m.json")
    # A dict is named "scene".
    expect_error(lambda: phongfit.fit_varying(scene),
                 "scene: images: a per-pixel fit needs an image scene, and this one lists no "
                 "images")


def test_bad_options(repo):
    scene_file = repo / "data/images/scene.json"
    expect_error(lambda: phongfit.fit_varying(scene_file, fix={"kd": 0.5}), "kd",
                 "cannot be held")
    expect_error(lambda: phongfit.fit_varying(scene_file, model="cook-torrance"),
                 "model: unknown model 'cook-torrance'")
    expect_error(lambda: phongfit.fit_varying(scene_file, threads=-2), "num_threads", "-2")
    expect_error(lambda: phongfit.fit_varying(scene_file, vary=3), "vary", "3")
    # The command line's --vary "" is a uniform fit; fit_varying must vary something.
    expect_error(lambda: phongfit.fit_varying(scene_file, vary=""),
                 'vary: expected a parameter name (kd, kd,ks or kd,ks,shininess), got ""')
    expect_error(lambda: phongfit.fit_varying(scene_file, base_dir=repo),
                 "base_dir: only for a scene given as a dict")


def test_render_of_samples_refuses_a_material_with_maps(binary, tmp_path, repo):
    # Samples have no pixel: shading them with the shared material alone would be wrong
    # silently; `phongfit render --samples` refuses such a material too.
    scene_file = repo / "data/images/scene.json"
    samples = phongfit.load_samples(scene_file)
    del samples["view"], samples["pixel"]
    result = phongfit.fit_varying(scene_file)
    expect_error(lambda: phongfit.render(scene_file, result, samples),
                 "material: maps: the material varies per pixel")
    cli_fit_varying(binary, tmp_path, scene_file, "--vary", "kd")
    expect_error(lambda: phongfit.render(scene_file, tmp_path / "m.json", samples),
                 "m.json: maps: the material varies per pixel")
    # Without "maps", the shared material renders.
    del result["maps"]
    assert phongfit.render(scene_file, result, samples).shape == (len(samples["light"]), 3)


# ---- texture space: a UV sphere seen by cameras of their own ----

def uv_sphere_obj(rings, segments):
    """A unit sphere at the origin as OBJ text with normals and UVs (the library's UvSphere:
    u = j / segments around, v = 1 - i / rings from the pole at +z down)."""
    lines = []
    for i in range(rings + 1):
        theta = math.pi * i / rings
        for j in range(segments + 1):
            phi = 2 * math.pi * j / segments
            n = (math.sin(theta) * math.cos(phi), math.sin(theta) * math.sin(phi),
                 math.cos(theta))
            lines.append("v %.17g %.17g %.17g" % n)
            lines.append("vn %.17g %.17g %.17g" % n)
            lines.append("vt %.17g %.17g" % (j / segments, 1 - i / rings))

    def vertex(i, j):
        k = i * (segments + 1) + j + 1  # OBJ counts from 1
        return f"{k}/{k}/{k}"

    for i in range(rings):
        for j in range(segments):
            # Counter-clockwise from outside; at a pole the triangle with no area is left out.
            if i != 0:
                lines.append(f"f {vertex(i, j)} {vertex(i + 1, j + 1)} {vertex(i, j + 1)}")
            if i != rings - 1:
                lines.append(f"f {vertex(i, j)} {vertex(i + 1, j)} {vertex(i + 1, j + 1)}")
    return "\n".join(lines) + "\n"


def pinhole_at(eye):
    return {"pinhole": {"fx": 90, "fy": 90, "cx": 31.5, "cy": 31.5, "position": list(eye),
                        "look_at": [0, 0, 0], "up": [0, 0, 1]}}


TRUTH = {"model": "blinn-phong", "ka": [0.2, 0.15, 0.1], "kd": [0.6, 0.4, 0.3],
         "ks": [0.5, 0.5, 0.45], "shininess": 25.0,
         "attenuation": {"constant": 1.0, "linear": 0.1, "quadratic": 0.05}}


@pytest.fixture()
def mesh_scene(binary, tmp_path):
    """tests/texel_maps_test.cc's scene: the UV sphere seen by four cameras, each under five
    point lights (20 views of 64 x 64, each with its own camera), rendered from TRUTH by
    `phongfit render --into-scene` as linear OpenEXR."""
    folder = tmp_path / "scene"
    folder.mkdir()
    (folder / "sphere.obj").write_text(uv_sphere_obj(24, 48))
    eyes = [(4, 0, 1), (0, 4, 1.5), (-4, 0, 0.5), (0, -4, 1)]
    lights = [[3, 2, 3, 1], [-2, 3, 2, 1], [2, -3, 2.5, 1], [-3, -2, 1, 1], [0.5, 0.5, 4, 1]]
    scene = {
        "ambient": [0.1, 0.1, 0.12],
        "lights": [{"position": p} for p in lights],
        "images": {
            "size": [64, 64], "geometry": {"mesh": "sphere.obj"}, "encoding": "linear",
            "camera": pinhole_at(eyes[0]),
            "views": [{"file": f"view_{c}_{l}.exr", "light": l, "camera": pinhole_at(eye)}
                      for c, eye in enumerate(eyes) for l in range(len(lights))],
        },
    }
    (folder / "scene.json").write_text(json.dumps(scene))
    (folder / "truth.json").write_text(json.dumps(TRUTH))
    assert run(binary, "render", folder / "scene.json", "-m", folder / "truth.json",
               "--into-scene", "-q") == 0
    return folder / "scene.json"


def test_texture_space_maps(binary, tmp_path, mesh_scene):
    result = phongfit.fit_varying(mesh_scene, map_size=16)
    maps = result["maps"]
    assert maps["space"] == "uv"
    assert maps["kd"].shape == maps["kd_standard_error"].shape == (16, 16, 3)
    assert maps["fitted"].shape == (16, 16)
    # One material everywhere: every texel the views determine has its kd, to the float32
    # rounding of the views; the fitted ones are those with samples.
    fitted = (maps["fitted"] & 1) != 0
    assert 128 < fitted.sum() == result["fit"]["pixels_fitted"]
    np.testing.assert_allclose(maps["kd"][fitted], np.broadcast_to(TRUTH["kd"], (fitted.sum(), 3)),
                               rtol=1e-5)
    # The command line's fit of the same views, to the bit.
    cli, images = cli_fit_varying(binary, tmp_path, mesh_scene, "--vary", "kd", "--map-size", 16)
    assert cli["maps"]["space"] == "uv"
    compare_with_the_command_line(result, cli, images)
    # Views with cameras of their own have no common pixels.
    expect_error(lambda: phongfit.fit_varying(mesh_scene),
                 "per-pixel maps need one camera for all views")
