"""A bounded wire-level fuzz of a real dfm-server: every method of the Modeler service.

The requests are made from the service descriptor (so a new RPC is fuzzed without editing
this file), with hostile values: ids that do not exist (and ids of the root, of a node's
own children), NaN, infinities and huge numbers, unknown enum numbers, long and odd
strings, random bytes as scene files, images and uploads, cyclic moves and adoptions, and
random bytes as whole serialized requests through a generic channel with identity
serializers. After every call:

- the server process is alive and answers GetServerInfo;
- GetScene answers with a well-formed tree (unique ids, parent and children agree, every
  parameter finite);
- a call that was refused left the scene exactly as it was (the deterministic
  serialization of GetScene, revision included, is unchanged).

At the end the scene the server saves loads back into it. The seed is fixed, so a
failure replays; the run stops after MAX_CALLS calls or TIME_BUDGET_S seconds, whichever
comes first, and the failure message names the call (method, request) that broke it.
Its own server allows custom shaders, so SetCustomShader is fuzzed past the permission
check.
"""

import json
import math
import os
import random
import time

import grpc
import pytest

from dfm._stubs import pb
from conftest import EMPTY_SCENE, ServerProcess

# Fixed in the suite; DFM_FUZZ_SEED and DFM_FUZZ_SECONDS explore further by hand.
SEED = int(os.environ.get("DFM_FUZZ_SEED", "147"))
MAX_CALLS = 8000 if "DFM_FUZZ_SECONDS" not in os.environ else 10**9
TIME_BUDGET_S = float(os.environ.get("DFM_FUZZ_SECONDS", "30"))
CALL_TIMEOUT_S = 5.0          # a refused request answers at once; jobs are cancelled here
SERVICE = pb.DESCRIPTOR.services_by_name["Modeler"]
PREFIX = f"/{SERVICE.full_name}/"

INT32 = (0, 1, -1, 2, 3, 17, 4097, 65536, 2**31 - 1, -2**31)
UINT32 = (0, 1, 2, 3, 17, 1025, 4097, 65536, 2**31, 2**32 - 1)
INT64 = INT32 + (2**63 - 1, -2**63)
UINT64 = UINT32 + (2**63, 2**64 - 1)
FLOATS = (0.0, -0.0, 1.0, -1.0, 0.5, 1e-45, 1e30, -1e30, 3.4e38, float("nan"),
          float("inf"), float("-inf"))
DOUBLES = FLOATS + (1e308, -1e308, 5e-324)


def finite(x) -> bool:
    return isinstance(x, (int, bool)) or math.isfinite(x)


class Fuzzer:
    def __init__(self, address: str, rng: random.Random):
        self.rng = rng
        self.address = address
        self.channel = None
        self.reconnects = 0
        self.reconnect()
        catalogue = self.unary("GetCatalogue", pb.GetCatalogueRequest())
        self.kind_names = [k.name for k in catalogue.kinds]
        self.param_names = sorted({p.name for k in catalogue.kinds for p in k.params} |
                                  {p.name for p in catalogue.render_settings})
        self.ids = [1]
        self.upload_ids = ["", "0", "upload-1", "x" * 300]
        self.saved_scene = ""

    # -- plumbing --
    def reconnect(self):
        """A fresh channel (and so a fresh HTTP/2 connection) to the server."""
        if self.channel is not None:
            self.channel.close()
            self.reconnects += 1
        self.channel = grpc.insecure_channel(self.address, options=[
            ("grpc.max_receive_message_length", -1), ("grpc.max_send_message_length", -1)])
        grpc.channel_ready_future(self.channel).result(timeout=60)

    def probe(self, name, request, timeout):
        """``unary`` for the checks between fuzzed calls. After thousands of calls on one
        connection, gRPC 1.51 has once refused a plain GetServerInfo with
        RESOURCE_EXHAUSTED "received initial metadata size exceeds limit": the
        connection's header state, not the server. Then the check is made again on a new
        connection, which must answer; any other failure fails the test."""
        try:
            return self.unary(name, request, timeout=timeout)
        except grpc.RpcError as e:
            if e.code() != grpc.StatusCode.RESOURCE_EXHAUSTED or "metadata size" not in (e.details() or ""):
                raise
        self.reconnect()
        return self.unary(name, request, timeout=timeout)

    def method(self, name):
        return SERVICE.methods_by_name[name]

    def unary(self, name, request, timeout=CALL_TIMEOUT_S):
        m = self.method(name)
        reply_class = getattr(pb, m.output_type.name)
        call = self.channel.unary_unary(PREFIX + name,
                                        request_serializer=lambda r: r.SerializeToString(),
                                        response_deserializer=reply_class.FromString)
        return call(request, timeout=timeout)

    def call_raw(self, name, payload: bytes):
        """Sends bytes as the request of ``name``; the gRPC status code."""
        m = self.method(name)
        try:
            if m.server_streaming:
                call = self.channel.unary_stream(PREFIX + name, request_serializer=None,
                                                 response_deserializer=None)
                self.drain(call(payload, timeout=CALL_TIMEOUT_S), limit=1)
            else:
                call = self.channel.unary_unary(PREFIX + name, request_serializer=None,
                                                response_deserializer=None)
                call(payload, timeout=CALL_TIMEOUT_S)
            return grpc.StatusCode.OK
        except grpc.RpcError as e:
            return e.code()

    def drain(self, stream, limit):
        """Reads at most ``limit`` messages of a stream (a scene or frame subscription
        never ends by itself), then cancels it."""
        try:
            for i, _ in enumerate(stream):
                if i + 1 >= limit:
                    break
        finally:
            stream.cancel()

    def call(self, name, request):
        """Sends a message as the request of ``name``; the gRPC status code."""
        m = self.method(name)
        if m.server_streaming:
            call = self.channel.unary_stream(PREFIX + name,
                                             request_serializer=lambda r: r.SerializeToString(),
                                             response_deserializer=None)
            try:
                self.drain(call(request, timeout=CALL_TIMEOUT_S), limit=1 << 30
                           if name in ("ImportMesh", "ExportMesh") else 1)
                return grpc.StatusCode.OK
            except grpc.RpcError as e:
                return e.code()
        try:
            reply = self.unary(name, request)
        except grpc.RpcError as e:
            return e.code()
        if name == "BeginUpload":
            self.upload_ids.append(reply.upload_id)
        if name == "SaveScene":
            self.saved_scene = reply.content
        return grpc.StatusCode.OK

    # -- values --
    def pick(self, values):
        return values[self.rng.randrange(len(values))]

    def node_id(self):
        r = self.rng.random()
        if r < 0.75:
            return self.pick(self.ids)
        return self.pick((0, max(self.ids) + 1, 2**31, 2**32 - 1, self.rng.randrange(1, 1000)))

    def string(self, field_name):
        r = self.rng.random()
        if "kind" in field_name and r < 0.7:
            return self.pick(self.kind_names)
        if field_name in ("name",) and r < 0.4:
            return self.pick(self.param_names + ["Sphere 1", "Scene", "Lighting"])
        if "upload" in field_name and r < 0.7:
            return self.pick(self.upload_ids)
        if "file_name" in field_name and r < 0.7:
            return self.pick(["a.obj", "a.off", "a.ply", "a.stl", "a.df", "a", ".obj",
                              "../../../etc/passwd.obj", "x" * 5000 + ".obj"])
        if "content" in field_name and r < 0.6:
            return self.scene_text()
        return self.pick(["", " ", "a", "\u00fc\u2202\u2603", "\x00", "x" * 129,
                          "y" * 100_000, "%s%n%x", "\U0001f600" * 40,
                          "".join(chr(self.rng.randrange(1, 0xD7FF)) for _ in range(20))])

    def scene_text(self):
        """A scene file: a damaged copy of the saved scene, JSON of the wrong shape, or
        random text."""
        r = self.rng.random()
        base = self.saved_scene
        if base and r < 0.5:
            b = bytearray(base.encode())
            for _ in range(self.rng.randrange(1, 6)):
                at = self.rng.randrange(len(b))
                op = self.rng.randrange(3)
                if op == 0:
                    b[at] = self.rng.randrange(32, 127)
                elif op == 1:
                    del b[at:at + self.rng.randrange(1, 50)]
                else:
                    b[at:at] = self.pick([b"-1e309", b"NaN", b"{", b"]", b"4294967296",
                                          b"\"children\":[1]", b"null"])
            return b.decode("utf-8", "replace")
        if r < 0.8:
            doc = self.pick([
                {"format": "dfm-scene", "version": 1},
                {"format": "dfm-scene", "version": 1, "next_id": 3,
                 "root": {"id": 1, "kind": "root", "children": [
                     {"id": 1, "kind": "distance_field", "children": []}]}},
                {"format": "dfm-scene", "version": 1, "next_id": 2**40,
                 "root": {"id": 1, "kind": "root", "children": [
                     {"id": 2, "kind": "distance_field", "children": [
                         {"id": 3, "kind": "sphere", "params": {"radius": 1e39}}]}]}},
                {"format": "dfm-scene", "version": 99},
                [1, 2, 3], "dfm-scene", None, 1e308,
            ])
            return json.dumps(doc)
        return bytes(self.rng.randrange(256) for _ in range(self.rng.randrange(0, 2000))
                     ).decode("latin-1")

    def random_bytes(self):
        n = self.pick((0, 1, 11, 12, 13, 100, 4096, 70_000))
        data = bytearray(self.rng.randrange(256) for _ in range(min(n, 4096)))
        data *= max(1, n // max(1, len(data)))
        if self.rng.random() < 0.3:  # a PNG or JPEG signature in front of garbage
            data[:0] = self.pick([b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff\xe0"])
        return bytes(data)

    def scalar(self, field):
        t = field.type
        name = field.name
        if t == field.TYPE_BOOL:
            return self.rng.random() < 0.5
        if t == field.TYPE_STRING:
            return self.string(name)
        if t == field.TYPE_BYTES:
            return self.random_bytes()
        if t == field.TYPE_ENUM:
            numbers = [v.number for v in field.enum_type.values]
            return self.pick(numbers + [max(numbers) + 1, -1, 2**31 - 1, 999])
        if t in (field.TYPE_FLOAT,):
            return self.pick(FLOATS) if self.rng.random() < 0.7 else self.rng.uniform(-10, 10)
        if t in (field.TYPE_DOUBLE,):
            return self.pick(DOUBLES) if self.rng.random() < 0.7 else self.rng.uniform(-10, 10)
        if t in (field.TYPE_UINT32, field.TYPE_FIXED32):
            if name in ("id", "parent", "new_parent", "node_id", "adopt", "children"):
                return self.node_id()
            return self.pick(UINT32)
        if t in (field.TYPE_UINT64, field.TYPE_FIXED64):
            return self.pick(UINT64)
        if t in (field.TYPE_INT32, field.TYPE_SINT32, field.TYPE_SFIXED32):
            return self.pick(INT32)
        return self.pick(INT64)

    def fill(self, message, depth=0):
        """Sets a random subset of ``message``'s fields to hostile values."""
        for field in message.DESCRIPTOR.fields:
            if self.rng.random() < 0.35:
                continue
            repeated = field.label == field.LABEL_REPEATED
            if field.type == field.TYPE_MESSAGE:
                if depth > 3:
                    continue
                if repeated:
                    for _ in range(self.pick((0, 1, 1, 2, 5))):
                        self.fill(getattr(message, field.name).add(), depth + 1)
                else:
                    self.fill(getattr(message, field.name), depth + 1)
                    getattr(message, field.name).SetInParent()
                continue
            if field.name == "name" and message.DESCRIPTOR.name == "Param":
                value = self.pick(self.param_names) if self.rng.random() < 0.8 else \
                    self.string("name")
                setattr(message, field.name, value)
                continue
            if repeated:
                count = self.pick((0, 1, 2, 3, 4, 7, 3000 if field.type != field.TYPE_BYTES
                                   and field.type != field.TYPE_STRING else 1))
                getattr(message, field.name).extend(self.scalar(field) for _ in range(count))
            else:
                setattr(message, field.name, self.scalar(field))
        return message

    def request(self, name):
        m = self.method(name)
        return self.fill(getattr(pb, m.input_type.name)())

    # -- targeted cases the random fill rarely hits --
    def cyclic_edits(self, scene):
        """Requests that would make the tree a cycle or detach the fixed nodes: a node
        moved under itself or under one of its descendants, the root moved, an operator
        adopting its own ancestor or the same node twice."""
        parents = {n.id: n.parent for n in scene.nodes}
        out = []
        for n in scene.nodes:
            if n.children:
                child = n.children[-1]
                out.append(("MoveNode", pb.MoveNodeRequest(id=n.id, new_parent=child, index=-1)))
                out.append(("AddNode", pb.AddNodeRequest(kind_name="union", adopt=[child, n.id],
                                                         index=-1)))
            out.append(("MoveNode", pb.MoveNodeRequest(id=n.id, new_parent=n.id, index=-1)))
            grand = parents.get(parents.get(n.id, 0), 0)
            if grand:
                out.append(("MoveNode", pb.MoveNodeRequest(id=grand, new_parent=n.id, index=0)))
        out.append(("MoveNode", pb.MoveNodeRequest(id=1, new_parent=2, index=-1)))
        out.append(("AddNode", pb.AddNodeRequest(kind_name="union", adopt=[1], index=-1)))
        if len(self.ids) > 3:
            a = self.pick(self.ids[3:])
            out.append(("AddNode", pb.AddNodeRequest(kind_name="union", adopt=[a, a], index=-1)))
        return out

    def upload_then_import(self):
        """An upload of random bytes under a mesh or grid name, then ImportMesh of it."""
        file_name = self.pick(["r.obj", "r.off", "r.ply", "r.stl", "r.df"])
        data = self.random_bytes()
        if file_name == "r.df" and self.rng.random() < 0.5:
            # A .df header with hostile dimensions in front of the garbage.
            data = b"".join(int(v).to_bytes(4, "little", signed=False) for v in
                            (self.pick((0, 1, 2**31, 2**32 - 1)),) * 3) + data
        try:
            up = self.unary("BeginUpload", pb.BeginUploadRequest(file_name=file_name,
                                                                 total_bytes=len(data)))
        except grpc.RpcError:
            return [("BeginUpload", pb.BeginUploadRequest(file_name=file_name,
                                                          total_bytes=len(data)))]
        self.upload_ids.append(up.upload_id)
        return [("UploadChunk", pb.UploadChunkRequest(upload_id=up.upload_id, offset=0,
                                                      data=data)),
                ("ImportMesh", pb.ImportMeshRequest(upload_id=up.upload_id,
                                                    resolution=self.pick((0, 8, 16, 513)),
                                                    parent=self.node_id()))]


def check_scene(scene):
    """A well-formed tree: unique ids, parents and children agree, finite parameters."""
    by_id = {}
    for n in scene.nodes:
        assert n.id not in by_id, f"node id {n.id} appears twice"
        by_id[n.id] = n
    assert scene.nodes and scene.nodes[0].parent == 0, "the first node is the root"
    for n in scene.nodes:
        for c in n.children:
            assert c in by_id, f"node {n.id} names a child {c} that is not in the scene"
            assert by_id[c].parent == n.id, f"node {c} is a child of {n.id} but names {by_id[c].parent}"
        if n.parent:
            assert n.id in by_id[n.parent].children, f"node {n.id} is missing from its parent"
        for p in n.params:
            assert all(finite(v) for v in p.value), f"node {n.id} {p.name} = {list(p.value)}"
    for p in scene.render_settings:
        assert all(finite(v) for v in p.value), f"render setting {p.name} = {list(p.value)}"
    # Reachable from the root, so there is no cycle.
    seen, todo = set(), [scene.nodes[0].id]
    while todo:
        i = todo.pop()
        assert i not in seen, f"node {i} is reached twice: a cycle"
        seen.add(i)
        todo.extend(by_id[i].children)
    assert seen == set(by_id), f"nodes not under the root: {sorted(set(by_id) - seen)}"


def describe(request) -> str:
    text = repr(request) if not isinstance(request, bytes) else f"{len(request)} raw bytes " \
        f"{request[:40]!r}"
    return text if len(text) < 600 else text[:600] + "..."


@pytest.fixture
def fuzz_server():
    # The default viewer timeout (60 s) outlasts the run: no viewer closes by itself
    # (which ends its group) between the two looks at the scene around a call.
    s = ServerProcess("--scene", str(EMPTY_SCENE), "--allow-custom-shaders",
                      "--frame-budget-ms", "200")
    yield s
    s.stop()


def test_every_method_survives_hostile_requests(fuzz_server):
    rng = random.Random(SEED)
    f = Fuzzer(fuzz_server.address, rng)
    methods = [m.name for m in SERVICE.methods]
    assert len(methods) >= 38, methods
    # A few nodes to aim at: an operator over two primitives under a transform.
    for kind in ("sphere", "box"):
        f.unary("AddNode", pb.AddNodeRequest(kind_name=kind, index=-1))
    scene = f.unary("GetScene", pb.GetSceneRequest())
    leaves = [n.id for n in scene.nodes if n.kind_name in ("sphere", "box")]
    f.unary("AddNode", pb.AddNodeRequest(kind_name="union", adopt=leaves, index=-1))
    scene = f.unary("GetScene", pb.GetSceneRequest())
    f.unary("AddNode", pb.AddNodeRequest(kind_name="rigid_transform",
                                         adopt=[scene.nodes[2].id], index=-1))
    f.saved_scene = f.unary("SaveScene", pb.SaveSceneRequest()).content

    started = time.monotonic()
    counts = {m: 0 for m in methods}
    seconds = {m: 0.0 for m in methods}
    refused = 0
    calls = 0
    queue = []
    while calls < MAX_CALLS and time.monotonic() - started < TIME_BUDGET_S:
        before = f.probe("GetScene", pb.GetSceneRequest(), timeout=30)
        f.ids = [n.id for n in before.nodes]
        if not queue:
            r = rng.random()
            if r < 0.08:
                cyclic = f.cyclic_edits(before)
                queue.extend(rng.sample(cyclic, min(3, len(cyclic))))
            elif r < 0.12:
                queue.extend(f.upload_then_import())
            elif r < 0.30:
                name = methods[calls % len(methods)]  # every method, round robin
                queue.append((name, f.random_bytes() if rng.random() < 0.5
                              else f.request(name).SerializeToString()[:-1] or b"\xff"))
            else:
                name = methods[calls % len(methods)] if r < 0.6 else rng.choice(methods)
                queue.append((name, f.request(name)))
        name, request = queue.pop(0)
        counts[name] += 1
        calls += 1
        t0 = time.monotonic()
        if isinstance(request, bytes):
            code = f.call_raw(name, request)
        else:
            code = f.call(name, request)
        seconds[name] += time.monotonic() - t0
        what = f"call {calls} {name}({describe(request)}) answered {code.name}"
        assert fuzz_server.alive(), f"the server died after {what}:\n" + \
            fuzz_server.stderr_text()
        f.probe("GetServerInfo", pb.GetServerInfoRequest(), timeout=30)
        after = f.probe("GetScene", pb.GetSceneRequest(), timeout=30)
        check_scene(after)
        if code not in (grpc.StatusCode.OK, grpc.StatusCode.DEADLINE_EXCEEDED,
                        grpc.StatusCode.CANCELLED):
            refused += 1
            assert after.SerializeToString(deterministic=True) == \
                before.SerializeToString(deterministic=True), \
                f"the scene changed after {what}"
        if calls % 20 == 0:
            f.saved_scene = f.probe("SaveScene", pb.SaveSceneRequest(), timeout=30).content
    elapsed = time.monotonic() - started
    print(f"wire fuzz: {calls} calls in {elapsed:.1f} s, {refused} refused, "
          f"{f.reconnects} new connections; "
          f"per method: {counts}; slowest: " +
          ", ".join(f"{m} {seconds[m]:.1f} s" for m in sorted(seconds, key=seconds.get)[-5:]))
    assert all(counts[m] > 0 for m in methods), \
        f"methods never called: {[m for m in methods if not counts[m]]}"
    assert refused > calls // 4, "most hostile requests must be refused"

    # The scene the server holds now is one it accepts: save, load it back, same tree.
    saved = f.unary("SaveScene", pb.SaveSceneRequest(), timeout=30)
    before = f.unary("GetScene", pb.GetSceneRequest())
    f.unary("LoadScene", pb.LoadSceneRequest(content=saved.content), timeout=30)
    after = f.unary("GetScene", pb.GetSceneRequest())
    assert [(n.id, n.kind, n.name, list(n.children), [list(p.value) for p in n.params])
            for n in after.nodes] == \
        [(n.id, n.kind, n.name, list(n.children), [list(p.value) for p in n.params])
         for n in before.nodes]
    assert fuzz_server.alive()


def test_move_and_delete_of_node_zero_are_refused(fuzz_server):
    """Id 0 is proto3's default (a field left out); MoveNode and DeleteNode of it aborted
    the server once (SceneHost read the node before the graph checked it)."""
    f = Fuzzer(fuzz_server.address, random.Random(SEED))
    before = f.unary("GetScene", pb.GetSceneRequest())
    for name, request in (("MoveNode", pb.MoveNodeRequest(id=0, new_parent=2, index=-1)),
                          ("MoveNode", pb.MoveNodeRequest()),
                          ("DeleteNode", pb.DeleteNodeRequest(id=0, subtree=True)),
                          ("DeleteNode", pb.DeleteNodeRequest())):
        with pytest.raises(grpc.RpcError) as e:
            f.unary(name, request)
        assert e.value.code() == grpc.StatusCode.NOT_FOUND, (name, e.value.details())
        assert fuzz_server.alive()
    assert f.unary("GetScene", pb.GetSceneRequest()) == before
