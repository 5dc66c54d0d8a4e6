"""client.events(): the scene event stream."""

import time

import pytest

import dfm
from conftest import eventually


def next_of_kind(events, kind, timeout=20):
    deadline = time.monotonic() + timeout
    while True:
        ev = events.get(max(deadline - time.monotonic(), 0.01))
        if ev.kind == kind:
            return ev


def test_snapshot_then_one_event_per_edit(client):
    scene = client.scene
    with client.events(timeout=20) as events:
        first = next(events)
        assert isinstance(first, dfm.SceneEvent)
        assert first.kind == "SNAPSHOT"
        assert first.revision == scene.revision
        assert [n.id for n in first.scene.nodes[:3]] == [1, 2, 3]

        s = scene.sphere(radius=1.5, name="Evented")
        added = events.get(20)
        assert added.kind == "NODE_ADDED"
        assert added.revision == scene.revision == first.revision + 1
        assert added.nodes[0] == s and added.nodes[0].snapshot.name == "Evented"
        assert added.nodes[0].snapshot.params["radius"] == pytest.approx(1.5)
        assert added.nodes[1] == scene.distance_field
        assert "Sphere" in added.label or "Evented" in added.label

        s.set(radius=2)
        changed = events.get(20)
        assert changed.kind == "PARAMS_CHANGED"
        assert changed.nodes[0].snapshot.params["radius"] == pytest.approx(2)
        assert changed.revision == added.revision + 1

        s.rename("Renamed")
        assert events.get(20).kind == "NODE_RENAMED"

        scene.set_render_settings(max_steps=100)
        rs = events.get(20)
        assert rs.kind == "RENDER_SETTINGS_CHANGED"
        assert rs.scene.render_settings["max_steps"] == 100

        t = s.translate(1, 0, 0)
        ev = events.get(20)
        assert ev.kind == "NODE_ADDED" and ev.nodes[0] == t

        b = scene.box()
        assert events.get(20).kind == "NODE_ADDED"
        b.move(t, 0)
        moved = events.get(20)
        assert moved.kind == "NODE_MOVED"
        assert moved.nodes == [b, scene.distance_field, t]  # node, old parent, new parent
        b.move(scene.distance_field)
        assert events.get(20).kind == "NODE_MOVED"

        b.delete()
        deleted = events.get(20)
        assert deleted.kind == "NODE_DELETED" and deleted.removed_ids == [b.id]
        assert deleted.nodes[0] == scene.distance_field

        client.undo()
        replaced = events.get(20)
        assert replaced.kind == "SCENE_REPLACED"
        assert b in replaced.scene.nodes and s in replaced.scene.nodes

        with pytest.raises(dfm.InvalidArgument):
            scene.sphere(radius=-1)
        scene.box()
        assert events.get(20).kind == "NODE_ADDED"  # the rejected edit sent nothing


def test_events_from_another_client(server, client):
    with client.events(timeout=20) as events:
        assert next(events).kind == "SNAPSHOT"
        with dfm.connect(server.address) as other:
            box = other.scene.box()
        ev = next_of_kind(events, "NODE_ADDED")
        assert ev.nodes[0] == box


def test_cancel_ends_the_iteration(client):
    events = client.events()
    assert next(events).kind == "SNAPSHOT"
    assert client.info()["scene_subscriber_count"] >= 1
    events.cancel()
    assert events.cancelled
    assert list(events) == []
    assert eventually(lambda: client.info()["scene_subscriber_count"] == 0)


def test_timeout_ends_iteration_of_an_idle_stream(client):
    events = client.events(timeout=1.0)
    kinds = [e.kind for e in events]
    assert kinds == ["SNAPSHOT"]
    assert events.cancelled
    with pytest.raises(EOFError):
        events.get(1)


def test_get_times_out_and_the_stream_goes_on(client):
    with client.events() as events:
        assert events.get(20).kind == "SNAPSHOT"
        with pytest.raises(TimeoutError):
            events.get(0.2)  # nothing was edited
        assert not events.cancelled
        box = client.scene.box()
        ev = events.get(20)
        assert ev.kind == "NODE_ADDED" and ev.nodes[0] == box


def test_a_dropped_stream_is_cancelled(client):
    import gc
    events = client.events()
    assert next(events).kind == "SNAPSHOT"
    del events
    gc.collect()
    assert eventually(lambda: client.info()["scene_subscriber_count"] == 0)
