"""save/load (files on the client's disk), undo/redo and groups."""

import json

import pytest

import dfm
from dfm._stubs import pb


def structure(client):
    """Every node's snapshot: ids, kinds, names, tree and parameters."""
    return client.scene.get().snapshots()


def build(client):
    s = client.scene
    a = s.sphere(radius=1.25, name="Ball")
    b = s.box(size=(1, 2, 3))
    s.smooth_union(a, b.translate(1, 0, 0), radius=0.3)
    s.set_render_settings(max_steps=200)
    return a, b


def test_save_load_round_trip(client, tmp_path):
    build(client)
    path = tmp_path / "scene.json"
    revision = client.save(path)
    assert revision == client.scene.revision
    doc = json.loads(path.read_text())
    assert doc["format"] == "dfm-scene" and isinstance(doc["version"], int)
    saved = structure(client)
    settings = client.scene.render_settings()

    client.scene.find("Ball").set(radius=0.5)
    client.scene.cylinder()
    assert structure(client) != saved

    before = client.scene.revision
    new_revision = client.load(path)
    assert new_revision > before
    assert structure(client) == saved
    assert client.scene.render_settings() == settings
    assert client.dumps() == path.read_text()  # save -> load -> save is identical


def test_dumps_loads(client):
    build(client)
    text = client.dumps()
    saved = structure(client)
    client.scene.clear()
    assert client.scene.distance_field.children == []
    client.loads(text)
    assert structure(client) == saved
    client.loads(text.encode())
    assert structure(client) == saved


def test_load_is_undoable(client, tmp_path):
    a, _ = build(client)
    path = tmp_path / "scene.json"
    client.save(path)
    a.set(radius=0.75)
    edited = structure(client)
    client.load(path)
    assert a["radius"] == pytest.approx(1.25)
    client.undo()
    assert structure(client) == edited


@pytest.mark.parametrize("content", ["{", "", '{"format": "dfm-scene", "version": 999}',
                                     '{"format": "other"}', "[1, 2]"])
def test_damaged_file_is_invalid_argument_and_changes_nothing(client, tmp_path, content):
    build(client)
    saved, revision = structure(client), client.scene.revision
    path = tmp_path / "bad.json"
    path.write_text(content)
    with pytest.raises(dfm.InvalidArgument) as e:
        client.load(path)
    assert e.value.message
    assert client.scene.revision == revision and structure(client) == saved


def test_truncated_file_is_rejected(client, tmp_path):
    build(client)
    text = client.dumps()
    revision = client.scene.revision
    with pytest.raises(dfm.InvalidArgument):
        client.loads(text[: len(text) // 2])
    assert client.scene.revision == revision


def test_load_missing_local_file(client, tmp_path):
    with pytest.raises(FileNotFoundError):
        client.load(tmp_path / "nope.json")


def test_undo_redo_with_nothing_is_failed_precondition(fresh_client):
    with pytest.raises(dfm.FailedPrecondition) as e:
        fresh_client.undo()
    assert e.value.message
    with pytest.raises(dfm.FailedPrecondition):
        fresh_client.redo()
    assert fresh_client.scene.get().undo_label == ""


def test_undo_and_redo_restore_exactly(fresh_client):
    client = fresh_client
    scene = client.scene
    empty = structure(client)
    s = scene.sphere(radius=1.0)
    added = structure(client)
    assert scene.get().undo_label.startswith("Add")
    s.set(radius=2.0)
    label = client.undo()
    assert label and s["radius"] == pytest.approx(1.0)
    assert structure(client) == added
    label = client.undo()
    assert "Sphere" in label
    assert not s.exists() and structure(client) == empty
    assert client.redo() == label
    assert s.exists() and s["radius"] == pytest.approx(1.0)  # the same id comes back
    assert structure(client) == added
    client.redo()
    assert s["radius"] == pytest.approx(2.0)
    with pytest.raises(dfm.FailedPrecondition):
        client.redo()
    # a new edit after an undo discards the redo steps
    client.undo()
    scene.box()
    with pytest.raises(dfm.FailedPrecondition):
        client.redo()


def test_undo_never_reuses_ids(fresh_client):
    client = fresh_client
    a = client.scene.sphere()
    name = a.name
    client.undo()
    b = client.scene.sphere()
    assert b.id != a.id
    assert b.name == name  # the name counter was restored


def test_group_is_one_step(fresh_client):
    client = fresh_client
    s = client.scene.sphere(radius=1.0)
    with client.group("Drag"):
        for r in (1.1, 1.2, 1.3):
            s.set(radius=r)
        s.translate(1, 0, 0)
    assert s["radius"] == pytest.approx(1.3)
    assert client.scene.get().undo_label == "Drag"
    assert client.undo() == "Drag"
    assert s["radius"] == pytest.approx(1.0)
    assert s.parent == client.scene.distance_field  # the transform went too
    assert "Sphere" in client.undo()


def test_group_ends_when_the_block_raises(fresh_client):
    client = fresh_client
    s = client.scene.sphere(radius=1.0)
    with pytest.raises(ZeroDivisionError):
        with client.group("Broken"):
            s.set(radius=1.5)
            1 / 0
    s.set(radius=2.0)  # outside the group: a step of its own
    client.undo()
    assert s["radius"] == pytest.approx(1.5)
    assert client.undo() == "Broken"
    assert s["radius"] == pytest.approx(1.0)


def test_size_limits(client):
    """Scene files stream in chunks, with no cap but memory (test_durable.py): 17 MiB of
    blanks is refused for what it is, not for its size. The one-message LoadScene keeps
    the 16 MiB request limit."""
    revision = client.scene.revision
    with pytest.raises(dfm.InvalidArgument, match="not a scene file"):
        client.loads(" " * (17 << 20))
    with pytest.raises(dfm.ResourceExhausted):
        client._transport.call("LoadScene", pb.LoadSceneRequest(content=" " * (17 << 20)))
    assert client.scene.revision == revision
