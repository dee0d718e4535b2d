"""A scene is confined to its root before USD opens anything: for every kind of path a stage can
load (sublayers, references, payloads, variants, value clips, clip manifests and templates,
symlinks, MaterialX documents, their includes and textures, textures, file: URIs, absolute
paths, bare names USD would look for in the working directory), loading is refused in one line
and strace shows that no file outside the root was opened; a path outside the root gets the same
message whether or not it exists."""
import json
import os
import shutil
import subprocess
import sys

import pytest

from tests.conftest import REPO

HEADER = "#usda 1.0\n"
BALL = 'def Sphere "Ball"\n{\n    double radius = 1\n}\n'
CLIP = HEADER + 'def Xform "W"\n{\n    double x.timeSamples = { 0: 1 }\n}\n'
MTLX_SURFACE = ('<standard_surface name="sr" type="surfaceshader">{input}</standard_surface>'
                '<surfacematerial name="m" type="material"><input name="surfaceshader" type="surfaceshader" '
                'nodename="sr"/></surfacematerial>')


def _clips(*entries: str) -> str:
    lines = "".join(f"            {e}\n" for e in (*entries, 'string primPath = "/W"'))
    clips = f"    clips = {{\n        dictionary default = {{\n{lines}        }}\n    }}\n"
    return HEADER + f'def Xform "W" (\n{clips})\n{{\n}}\n'


def _mtlx(body: str) -> str:
    return f'<?xml version="1.0"?>\n<materialx version="1.38">{body}</materialx>\n'


def _material(asset: str) -> str:
    return HEADER + f'def Material "M" ( references = @{asset}@</MaterialX/Materials/m> ) {{}}\n'


def _cases(outside: str) -> dict[str, str]:
    """Scene name -> its text; every SECRET file lies in ``outside`` (next to the root)."""
    return {
        "sublayer": HEADER + "(\n    subLayers = [@../outside/SECRET_sub.usda@]\n)\n" + BALL,
        "reference": HEADER + 'def "R" ( references = @../outside/SECRET_ref.usda@ ) {}\n',
        "payload": HEADER + 'def "P" ( payload = @../outside/SECRET_payload.usda@ ) {}\n',
        "variant": HEADER + 'def "V" (\n    variants = {\n        string v = "a"\n    }\n    variantSets = "v"\n)\n{\n'
                   '    variantSet "v" = {\n        "a" {\n        }\n'
                   '        "b" (\n            references = @../outside/SECRET_variant.usda@\n        ) {\n        }\n'
                   '    }\n}\n',
        "clip": _clips("asset[] assetPaths = [@../outside/SECRET_clip.usda@]", "double2[] active = [(0, 0)]"),
        "manifest": _clips("asset[] assetPaths = [@./clip.usda@]", "asset manifestAssetPath = "
                           "@../outside/SECRET_manifest.usda@", "double2[] active = [(0, 0)]"),
        "template": _clips('string templateAssetPath = "../outside/SECRET_t.###.usda"', "double templateStartTime = 1",
                           "double templateEndTime = 2", "double templateStride = 1"),
        "clip_symlink": _clips("asset[] assetPaths = [@./link_clip.usda@]", "double2[] active = [(0, 0)]"),
        "sublayer_symlink": HEADER + "(\n    subLayers = [@./link_sub.usda@]\n)\n",
        "template_symlink": _clips('string templateAssetPath = "./linked.###.usda"', "double templateStartTime = 1",
                                   "double templateEndTime = 1", "double templateStride = 1"),
        "mtlx": _material("../outside/SECRET.mtlx"),
        "mtlx_include": _material("./include.mtlx"),
        "mtlx_texture": _material("./textured.mtlx"),
        "texture": HEADER + 'def Shader "T"\n{\n    uniform token info:id = "UsdUVTexture"\n'
                   '    asset inputs:file = @../outside/SECRET_tex.png@\n}\n',
        "file_uri": HEADER + f'def "U" ( references = @file://{outside}/SECRET_uri.usda@ ) {{}}\n',
        "absolute": HEADER + f'def "A" ( references = @{outside}/SECRET_abs.usda@ ) {{}}\n',
        "missing": HEADER + 'def "M" ( references = @../outside/SECRET_missing.usda@ ) {}\n',
        "bare_name": HEADER + 'def "B" ( references = @SECRET_bare.usda@ ) {}\n',
        "inside": (HEADER + "(\n    subLayers = [@./sub/inner.usda@]\n)\n"
                   + 'def "I" ( references = @./clip.usda@ ) {}\n'),
    }


EXPECT = {"bare_name": "is a bare name that is not beside the layer", "inside": None}


@pytest.fixture(scope="module")
def confined(tmp_path_factory):
    base = tmp_path_factory.mktemp("confine")
    root, outside = base / "root", base / "outside"
    (root / "sub").mkdir(parents=True)
    outside.mkdir()
    for name in ("sub", "ref", "payload", "variant", "clip", "manifest", "t.001", "t.002", "link", "linked", "uri",
                 "abs", "bare"):
        (outside / f"SECRET_{name}.usda").write_text(CLIP)
    (outside / "SECRET.mtlx").write_text(_mtlx(MTLX_SURFACE.format(input="")))
    (outside / "SECRET_inc.mtlx").write_text(_mtlx(""))
    (outside / "SECRET_tex.png").write_bytes(b"")
    (outside / "SECRET_mtex.png").write_bytes(b"")
    (root / "clip.usda").write_text(CLIP)
    (root / "sub" / "inner.usda").write_text(HEADER + BALL)
    (root / "link_clip.usda").symlink_to(outside / "SECRET_link.usda")
    (root / "link_sub.usda").symlink_to(outside / "SECRET_link.usda")
    (root / "linked.001.usda").symlink_to(outside / "SECRET_linked.usda")
    (root / "include.mtlx").write_text(_mtlx('<xi:include href="../outside/SECRET_inc.mtlx"/>'
                                             + MTLX_SURFACE.format(input="")))
    image = ('<image name="img" type="color3"><input name="file" type="filename" value="../outside/SECRET_mtex.png"/>'
             '</image>')
    (root / "textured.mtlx").write_text(_mtlx(image + MTLX_SURFACE.format(
        input='<input name="base_color" type="color3" nodename="img"/>')))
    scenes = {}
    for name, text in _cases(str(outside)).items():
        scenes[name] = root / f"scene_{name}.usda"
        scenes[name].write_text(text)
    shutil.copyfile(outside / "SECRET_bare.usda", base / "SECRET_bare.usda")  # in the loader's working directory
    return base, root, scenes


def test_no_file_outside_the_root_is_opened_for_any_escape(confined):
    if shutil.which("strace") is None:
        pytest.skip("strace is not installed")
    base, root, scenes = confined
    trace = base / "openat.txt"
    proc = subprocess.run(["strace", "-f", "-qq", "-e", "trace=open,openat,openat2", "-o", str(trace), sys.executable,
                           "-m", "tests.scenes.open_each", str(root), *map(str, scenes.values())],
                          cwd=base, capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONPATH": str(REPO)})
    if proc.returncode != 0 and "ptrace" in proc.stderr:
        pytest.skip(f"strace cannot trace here: {proc.stderr.strip()[:200]}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    results = {json.loads(line)["scene"]: json.loads(line) for line in proc.stdout.splitlines()}
    for name, scene in scenes.items():
        got = results[str(scene)]
        expected = EXPECT.get(name, "is outside the scene root")
        if expected is None:
            assert got["ok"], (name, got)
            continue
        assert not got["ok"] and expected in got["error"] and "\n" not in got["error"], (name, got)
    opened = trace.read_text()
    assert f"{root}/sub/inner.usda" in opened and f"{root}/clip.usda" in opened  # strace sees USD's opens
    leaked = [line for line in opened.splitlines() if "SECRET" in line]
    assert leaked == [], leaked[:5]


def test_the_message_is_the_same_whether_or_not_the_outside_file_exists(confined):
    from pipeline.scenes.errors import SceneError
    from pipeline.scenes.loading import load_scene

    _, root, scenes = confined
    messages = []
    for name, secret in (("reference", "SECRET_ref"), ("missing", "SECRET_missing")):
        with pytest.raises(SceneError) as caught:
            load_scene(str(scenes[name]), root=str(root))
        messages.append(str(caught.value).replace(f"scene_{name}", "SCENE").replace(secret, "FILE"))
    assert messages[0] == messages[1] and "outside the scene root" in messages[0]
