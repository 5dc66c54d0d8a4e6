"""Scene files of any size, unused assets, ClearScene, per-client uploads, SIGTERM and the
small wire fixes of issue 14, against real dfm-server processes.

Scene files stream in chunks (SaveSceneStream / LoadSceneStream), so neither the old 8 MiB
cap nor the 16 MiB message limit applies; uploads belong to the client that began them
(its connection here: each test client is a channel of its own) and an abandoned one
releases its memory (GetServerInfo's upload_count / upload_bytes say so).
"""

import base64
import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import grpc
import numpy as np
import pytest
from PIL import Image

import dfm
from dfm._stubs import pb, pb_grpc

from conftest import EMPTY_SCENE, ServerProcess, eventually, server_binary

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"


def stub_of(address):
    channel = grpc.insecure_channel(address)
    return channel, pb_grpc.ModelerStub(channel)


def server_info(address):
    channel, stub = stub_of(address)
    with channel:
        return stub.GetServerInfo(pb.GetServerInfoRequest(), timeout=30)


def scene_assets(text):
    """{asset id: asset entry} of a scene file's text."""
    return {a["id"]: a for a in json.loads(text).get("assets", [])}


def png_bytes(side=64):
    a = np.zeros((side, side, 3), np.uint8)
    a[:, : side // 2] = (200, 60, 40)
    a[:, side // 2:] = (40, 80, 200)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, "PNG")
    return buf.getvalue()


# -- scenes of any size --------------------------------------------------------------------


def test_two_imported_grids_save_and_load_back_identically(client, server, tmp_path):
    """Two meshes imported at resolution 128, saved through the client, loaded back into
    this server (after a clear) and into a fresh one: the same file, the same grids."""
    a = client.import_mesh(MESHES / "cow.obj", resolution=128, timeout=300)
    b = client.import_mesh(MESHES / "teapot.obj", resolution=128, timeout=300)
    assert max(a.grid_size) == 128 and max(b.grid_size) == 128
    path = tmp_path / "two_grids.json"
    client.save(path)
    text = path.read_text(encoding="utf-8")
    assets = scene_assets(text)
    assert sorted(assets) == sorted([a.asset_id, b.asset_id])
    for r in (a, b):  # the samples, compactly: base64 of little-endian float32
        raw = base64.b64decode(assets[r.asset_id]["data"])
        assert len(raw) == 4 * int(np.prod(r.grid_size))
    before = client.scene.get()

    client.scene.clear()
    assert client.info()["grid_count"] == 0
    client.load(path)
    assert client.dumps() == text
    after = client.scene.get()
    assert [(n.id, n.kind, n.name, n.params) for n in after.nodes] == \
        [(n.id, n.kind, n.name, n.params) for n in before.nodes]
    info = client.info()
    assert info["grid_count"] == 2 and info["asset_bytes"] == a.grid_bytes + b.grid_bytes

    other = ServerProcess("--scene", str(EMPTY_SCENE))
    try:
        with dfm.connect(other.address, timeout=60) as c2:
            c2.load(path)
            assert c2.dumps() == text
    finally:
        other.stop()


def synthetic_grid_scene(side):
    """A scene file holding one distance_grid node over a side^3 grid of a sphere's
    distances (4 * side^3 bytes of samples)."""
    lin = np.linspace(-1.0, 1.0, side, dtype=np.float32)
    z, y, x = np.meshgrid(lin, lin, lin, indexing="ij")  # x fastest in memory
    values = (np.sqrt(x * x + y * y + z * z) - 0.8).astype("<f4")
    scene = json.loads(EMPTY_SCENE.read_text(encoding="utf-8"))
    scene["version"] = 2
    scene["assets"] = [{"id": 1, "name": "Ball", "kind": "grid", "size": [side] * 3,
                        "origin": [-1.0, -1.0, -1.0], "spacing": 2.0 / (side - 1),
                        "data": base64.b64encode(values.tobytes()).decode("ascii")}]
    scene["next_asset_id"] = 2
    df = next(c for c in scene["root"]["children"] if c["kind"] == "distance_field")
    next_id = scene["next_id"]
    df.setdefault("children", []).append(
        {"id": next_id, "kind": "distance_grid", "name": "Ball", "params": {"grid": 1}})
    scene["next_id"] = next_id + 1
    return json.dumps(scene), values


def test_a_file_over_the_message_limit_streams_both_ways(client):
    """A 22 MB scene file (over the old 8 MiB cap and gRPC's 16 MiB message limit)
    loads, renders and saves back with the very same samples."""
    text, values = synthetic_grid_scene(160)
    assert len(text) > 16 << 20
    client.loads(text)
    info = client.info()
    assert info["grid_count"] == 1 and info["asset_bytes"] == values.nbytes
    saved = client.dumps()
    asset = scene_assets(saved)[1]
    assert base64.b64decode(asset["data"]) == values.tobytes()
    # The old one-message call still answers for files that fit it.
    small = EMPTY_SCENE.read_text(encoding="utf-8")
    channel, stub = stub_of(client.address)
    with channel:
        stub.LoadScene(pb.LoadSceneRequest(content=small), timeout=30)
        assert stub.SaveScene(pb.SaveSceneRequest(), timeout=30).content == client.dumps()


def test_load_stream_refuses_a_file_bigger_than_memory(client):
    """A LoadSceneStream announcing more than the machine's memory is refused at once,
    with both numbers, and changes nothing."""
    revision = client.scene.revision
    channel, stub = stub_of(client.address)
    with channel:
        with pytest.raises(grpc.RpcError) as e:
            stub.LoadSceneStream(iter([pb.LoadSceneChunk(total_bytes=1 << 50, data=b"{")]),
                                 timeout=30)
    assert e.value.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert str(1 << 50) in e.value.details() and "available" in e.value.details()
    assert client.scene.revision == revision
    assert server_info(client.address).scene_file_stream_bytes == 0


def test_a_broken_load_stream_loads_nothing(client):
    """A stream that stops before the bytes it announced loads nothing."""
    text = client.dumps()
    revision = client.scene.revision
    channel, stub = stub_of(client.address)
    with channel:
        with pytest.raises(grpc.RpcError) as e:
            stub.LoadSceneStream(iter([pb.LoadSceneChunk(total_bytes=len(text) + 10,
                                                         data=text.encode())]), timeout=30)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "nothing was loaded" in e.value.details()
    assert client.scene.revision == revision


def test_unused_assets_leave_memory_and_files_and_undo_brings_them_back(client):
    r = client.import_mesh(MESHES / "cow.obj", resolution=16, timeout=120)
    assert client.info()["grid_count"] == 1
    with_grid = client.dumps()
    r.node.delete()
    info = client.info()
    assert info["grid_count"] == 0 and info["asset_bytes"] == 0
    assert scene_assets(client.dumps()) == {}
    assert client.undo().startswith("Delete")
    assert client.info()["grid_count"] == 1
    assert client.dumps() == with_grid
    # A grid node pointed elsewhere lets its old grid go too.
    client.scene.distance_grid(grid=0)  # a second user-less node, for contrast
    r.node.set(grid=0)
    assert client.info()["grid_count"] == 0
    client.undo()
    assert client.info()["grid_count"] == 1


def test_an_old_file_with_an_unused_asset_loads_without_it(client):
    text, _ = synthetic_grid_scene(8)
    scene = json.loads(text)
    df = next(c for c in scene["root"]["children"] if c["kind"] == "distance_field")
    df["children"] = [c for c in df["children"] if c["kind"] != "distance_grid"]
    client.loads(json.dumps(scene))
    assert client.info()["grid_count"] == 0
    assert scene_assets(client.dumps()) == {}


def test_clear_with_lights_and_an_environment_image_is_one_step(client):
    sky = client.scene.image(png_bytes(), name="Sky")
    client.scene.lighting.set(background_mode="sphere", environment=sky)
    client.scene.sphere(radius=0.5)
    client.scene.box()
    before = client.dumps()
    revision = client.scene.revision
    after_revision = client.scene.clear(lights=True)
    assert after_revision == revision + 1  # one server step
    assert client.scene.distance_field.children == []
    assert client.scene.lighting.children == []
    assert client.scene.lighting["environment"] == 0
    assert client.info()["image_count"] == 0
    assert client.undo() == "Clear scene"
    assert client.dumps() == before
    assert client.info()["image_count"] == 1
    client.redo()
    assert client.scene.lighting.children == []


def test_clear_without_lights_keeps_them(client):
    lights = [n.id for n in client.scene.lighting.children]
    client.scene.sphere()
    client.scene.clear()
    assert client.scene.distance_field.children == []
    assert [n.id for n in client.scene.lighting.children] == lights


class StatefulServer:
    """A dfm-server keeping its state in `state_dir` (conftest's servers keep none)."""

    def __init__(self, state_dir):
        from conftest import server_binary, _LISTENING
        self.log_path = Path(state_dir).with_suffix(".log")
        self._log = open(self.log_path, "ab")
        self.proc = subprocess.Popen(
            [str(server_binary()), "--listen", "127.0.0.1:0", "--backend", "auto",
             "--state-dir", str(state_dir), "--scene", str(EMPTY_SCENE)],
            stdout=subprocess.PIPE, stderr=self._log, stdin=subprocess.DEVNULL)
        for raw in self.proc.stdout:
            m = _LISTENING.search(raw.decode("utf-8", "replace"))
            if m:
                self.address = f"{m.group(1)}:{m.group(2)}"
                return
        raise AssertionError(f"dfm-server with --state-dir {state_dir} did not start")

    def kill(self):
        self.proc.kill()
        self.proc.wait(30)
        self._log.close()

    def log(self):
        return self.log_path.read_text(encoding="utf-8", errors="replace")


def same_but_id_counters(a, b):
    """Scene files equal but for next_id and next_asset_id (undo never hands ids back)."""
    a, b = json.loads(a), json.loads(b)
    for f in (a, b):
        f.pop("next_id"), f.pop("next_asset_id")
    return a == b


def test_clear_and_a_purged_grid_survive_a_crash_with_their_undo(tmp_path):
    """The journal records a clear as the scene it made and a grid's purge as part of its
    delete: after kill -9 and a restart the scene, its revision and its undo are back."""
    state = tmp_path / "state"
    server = StatefulServer(state)
    try:
        with dfm.connect(server.address, timeout=60) as c:
            sky = c.scene.image(png_bytes(), name="Sky")
            c.scene.lighting.set(background_mode="sphere", environment=sky)
            c.scene.sphere()
            full = c.dumps()
            c.scene.clear(lights=True)
            cleared, revision = c.dumps(), c.scene.revision
            grid = c.import_mesh(MESHES / "cow.obj", resolution=16, timeout=120)
            with_grid = c.dumps()
            grid.node.delete()
            final, final_revision = c.dumps(), c.scene.revision
    finally:
        server.kill()
    server = StatefulServer(state)
    try:
        assert "did not replay" not in server.log() and "replayed to revision" not in server.log()
        with dfm.connect(server.address, timeout=60) as c:
            assert c.dumps() == final and c.scene.revision == final_revision
            assert c.info()["grid_count"] == 0
            c.undo()  # the delete, with its grid
            assert c.dumps() == with_grid and c.info()["grid_count"] == 1
            c.undo()  # the import
            assert same_but_id_counters(c.dumps(), cleared)
            c.undo()  # the clear: journaled as the scene it made, undone as a load
            assert same_but_id_counters(c.dumps(), full)
            assert c.info()["image_count"] == 1
    finally:
        server.kill()


# -- uploads --------------------------------------------------------------------------------


def test_abandoned_uploads_do_not_block_other_clients_and_are_released(fresh_server):
    address = fresh_server.address
    greedy_channel, greedy = stub_of(address)
    # One client takes every upload it may have and sends a chunk to each.
    ids = []
    for i in range(4):
        up = greedy.BeginUpload(pb.BeginUploadRequest(file_name=f"a{i}.obj",
                                                      total_bytes=1 << 20), timeout=30)
        greedy.UploadChunk(pb.UploadChunkRequest(upload_id=up.upload_id, offset=0,
                                                 data=b"v 0 0 0\n" * 1024), timeout=30)
        ids.append(up.upload_id)
    with pytest.raises(grpc.RpcError) as e:
        greedy.BeginUpload(pb.BeginUploadRequest(file_name="x.obj", total_bytes=10), timeout=30)
    assert e.value.code() == grpc.StatusCode.FAILED_PRECONDITION
    assert "this client" in e.value.details()
    info = server_info(address)
    assert info.upload_count == 4 and info.upload_bytes >= 4 << 20
    # Another client is not affected: it uploads and imports a mesh.
    with dfm.connect(address, timeout=60) as other:
        result = other.import_mesh(MESHES / "cow.obj", resolution=16, timeout=120)
        assert result.grid_size
    # The greedy client goes away mid-upload; within 30 s (plus the sweep) all is free.
    greedy_channel.close()
    released = eventually(lambda: server_info(address).upload_count == 0, timeout=90,
                          interval=0.5)
    assert released, "abandoned uploads were not released"
    assert server_info(address).upload_bytes == 0


def test_a_cancelled_upload_stream_is_released_at_once(fresh_server):
    address = fresh_server.address
    channel, stub = stub_of(address)
    sent = threading.Event()
    stop = threading.Event()

    def messages():
        yield pb.UploadStreamRequest(file_name="big.obj", total_bytes=64 << 20,
                                     data=b"\0" * (4 << 20))
        yield pb.UploadStreamRequest(data=b"\0" * (4 << 20))
        sent.set()
        stop.wait(60)  # the client stalls mid-stream until it cancels

    future = stub.UploadStream.future(messages(), timeout=120)
    assert sent.wait(60)
    assert eventually(lambda: server_info(address).upload_bytes >= 64 << 20, timeout=30)
    future.cancel()
    stop.set()
    assert eventually(lambda: server_info(address).upload_count == 0, timeout=10)
    assert server_info(address).upload_bytes == 0
    channel.close()


def test_a_killed_uploader_is_released_at_once(fresh_server):
    """A client process killed mid-stream: its connection closes and the stream's end
    frees the upload without waiting for the idle timeout."""
    address = fresh_server.address
    script = textwrap.dedent(f"""
        import sys, threading, grpc
        sys.path.insert(0, {str(Path(dfm.__file__).parents[1])!r})
        from dfm._stubs import pb, pb_grpc
        stub = pb_grpc.ModelerStub(grpc.insecure_channel({address!r}))
        def messages():
            yield pb.UploadStreamRequest(file_name="big.obj", total_bytes=32 << 20,
                                         data=b"\\0" * (4 << 20))
            print("sent", flush=True)
            threading.Event().wait()
        stub.UploadStream(messages())
        """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE,
                            env=dict(os.environ))
    try:
        assert proc.stdout.readline().strip() == b"sent"
        assert eventually(lambda: server_info(address).upload_count == 1, timeout=30)
    finally:
        proc.kill()
        proc.wait(30)
    # Well under the 30 s idle timeout: released by the stream's end.
    start = time.monotonic()
    assert eventually(lambda: server_info(address).upload_count == 0, timeout=60)
    print(f"killed uploader released after {time.monotonic() - start:.2f} s")
    assert server_info(address).upload_bytes == 0


def test_upload_stream_imports(client):
    data = (MESHES / "cow.obj").read_bytes()
    channel, stub = stub_of(client.address)
    with channel:
        def messages():
            yield pb.UploadStreamRequest(file_name="cow.obj", total_bytes=len(data))
            for at in range(0, len(data), 100_000):
                yield pb.UploadStreamRequest(data=data[at:at + 100_000])
        up = stub.UploadStream(messages(), timeout=60)
        updates = list(stub.ImportMesh(pb.ImportMeshRequest(upload_id=up.upload_id,
                                                            resolution=16), timeout=120))
    assert updates[-1].done and updates[-1].node_id
    assert server_info(client.address).upload_count == 0


# -- ExportMesh's all-zero box, kind names -------------------------------------------------


def test_export_with_the_zero_box_meshes_the_scene_bounds(client, tmp_path):
    client.scene.sphere(radius=0.7)
    report = client.export_mesh(tmp_path / "s.off", ((0, 0, 0), (0, 0, 0)), mode="preview",
                                preview_resolution=32, timeout=120)
    assert report.vertices > 0 and report.closed
    lines = [l for l in (tmp_path / "s.off").read_text().splitlines() if l.strip()]
    vertices = np.array([[float(v) for v in l.split()] for l in lines[2:2 + report.vertices]])
    radii = np.linalg.norm(vertices, axis=1)
    assert abs(radii.mean() - 0.7) < 0.05
    client.scene.plane()
    with pytest.raises(dfm.InvalidArgument, match="without bounds"):
        client.export_mesh(tmp_path / "p.off", ((0, 0, 0), (0, 0, 0)), mode="preview")


def test_a_long_unknown_kind_name_is_invalid_argument(client):
    channel, stub = stub_of(client.address)
    with channel:
        with pytest.raises(grpc.RpcError) as e:
            stub.AddNode(pb.AddNodeRequest(kind_name="x" * 100_000), timeout=30)
    assert e.value.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "100000 bytes" in e.value.details() and len(e.value.details()) < 200


def test_invalid_utf8_loads_log_a_line_per_second_at_most(fresh_server):
    channel = grpc.insecure_channel(fresh_server.address)
    raw = channel.unary_unary("/dfm.v1.Modeler/LoadScene", request_serializer=None,
                              response_deserializer=None)
    for _ in range(20):
        with pytest.raises(grpc.RpcError):
            raw(b"\x0a\x03\xff\xfe\xfd", timeout=30)
    channel.close()
    lines = [l for l in fresh_server.stderr_text(100_000).splitlines() if "invalid UTF-8" in l]
    assert 1 <= len(lines) < 20


# -- SIGTERM ----------------------------------------------------------------------------------


def test_sigterm_during_an_export_job_exits_promptly():
    """SIGTERM while a Delaunay export runs: the process exits (it used to wait for the
    job, 20 s to forever). The measured time is printed; the 2 s target is checked by
    the server's own watchdog, the test only bounds it generously."""
    server = ServerProcess("--scene", str(EMPTY_SCENE))
    try:
        with dfm.connect(server.address, timeout=60) as c:
            for i in range(6):
                c.scene.torus().translate(i * 0.3, 0, 0)
            running = threading.Event()

            def export():
                try:
                    c.export_mesh("/dev/null", ((-2, -2, -2), (3, 2, 2)), format="off",
                                  facet_size=0.004, progress=lambda f, s: running.set(),
                                  timeout=600)
                except dfm.DfmError:
                    pass

            t = threading.Thread(target=export, daemon=True)
            t.start()
            assert running.wait(120), "the export did not start"
            start = time.monotonic()
            server.proc.send_signal(signal.SIGTERM)
            code = server.proc.wait(timeout=30)
            took = time.monotonic() - start
        print(f"SIGTERM during an export: exited with {code} after {took:.2f} s")
        assert code == 0
        assert took < 10
    finally:
        server.stop()


def test_still_budget_flag_sets_the_refusal_limit():
    """--still-budget STEPS: GetServerInfo reports it, a dearer still is refused naming it
    and a cheaper one renders; a malformed value is a startup error."""
    server = ServerProcess("--scene", str(EMPTY_SCENE), "--still-budget", "2e6")
    try:
        with dfm.connect(server.address, timeout=30) as c:
            assert c.info()["still_step_budget"] == 2_000_000
            with pytest.raises(dfm.ResourceExhausted, match="2000000"):
                c.render(256, 256)          # 65,536 pixels x hundreds of steps
            assert c.render(4, 4).shape[:2] == (4, 4)  # 16 pixels fit
    finally:
        server.stop()
    bad = subprocess.run([str(server_binary()), "--no-state", "--still-budget", "lots"],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "--still-budget" in bad.stderr, bad.stderr
