"""client.info(): the memory the server reports (GetServerInfo)."""

import os

import pytest

MEMORY_KEYS = ("process_rss_bytes", "process_peak_rss_bytes", "node_count", "max_nodes",
               "param_slots", "max_param_slots", "program_bytes", "history_bytes",
               "event_log_bytes")


def _statm_rss_bytes(pid: int) -> int:
    with open(f"/proc/{pid}/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGESIZE")


def test_info_has_the_memory_fields(client):
    info = client.info()
    for key in MEMORY_KEYS:
        assert key in info, key
        assert isinstance(info[key], int) and info[key] >= 0, (key, info[key])


def test_node_count_follows_the_scene(client):
    # The minimal scene: root, Distance Field, Lighting and two lights.
    info = client.info()
    assert info["node_count"] == len(client.scene.nodes()) == 5
    client.scene.sphere(radius=1)
    client.scene.box(size=(1, 1, 1)).translate(2, 0, 0)  # a box and its rigid_transform
    client.scene.torus()
    info = client.info()
    assert info["node_count"] == 5 + 4 == len(client.scene.nodes())
    assert 0 < info["node_count"] <= info["max_nodes"]
    client.undo()  # the torus
    assert client.info()["node_count"] == 8


def test_parameter_slots_and_program_bytes_grow_with_the_scene(client):
    before = client.info()
    ball = client.scene.sphere(radius=1)
    ball.translate(1, 0, 0)
    after = client.info()
    assert after["param_slots"] > before["param_slots"] > 0
    assert after["program_bytes"] > before["program_bytes"] > 0
    ball.set(radius=2)  # a parameter edit: same program, same slots
    assert client.info()["param_slots"] == after["param_slots"]
    if after["max_param_slots"]:
        assert after["param_slots"] <= after["max_param_slots"]


def test_rss_is_the_server_process_own(server, client):
    if not os.path.exists(f"/proc/{server.proc.pid}/statm"):
        pytest.skip("no /proc here")
    info = client.info()
    reported = info["process_rss_bytes"]
    seen = _statm_rss_bytes(server.proc.pid)
    # Both are the same number read moments apart; allow for what one call allocates.
    assert reported == pytest.approx(seen, rel=0.25)
    assert 4 << 20 < reported < 64 << 30
    assert info["process_peak_rss_bytes"] >= reported


def test_history_bytes_grow_with_edits_and_stay_small(client):
    before = client.info()["history_bytes"]
    for i in range(20):
        client.scene.sphere(radius=0.1 + 0.01 * i)
    after = client.info()
    assert after["history_bytes"] > before
    # Deltas, not snapshots: 20 small additions cost kilobytes, not 20 scene copies.
    assert after["history_bytes"] - before < 20 * 4096
    assert after["event_log_bytes"] > 0



def test_the_serving_program_is_reported(client):
    # A few objects: the straight-line program; enough for the generator to switch (more
    # than 96 instructions, issue 17): templates. Each reported once a frame shows it.
    client.scene.sphere(radius=0.5)
    client.render(16, 12)
    info = client.info()
    assert info["evaluation"] == "straight-line"
    assert isinstance(info["programs_prepared"], int) and info["programs_prepared"] >= 0
    assert info["preparing"] in (False, True)
    for i in range(40):
        client.scene.sphere(radius=0.1).translate(0.3 * (i % 8), 0.1, 0.3 * (i // 8))
    client.render(16, 12)
    assert client.info()["evaluation"] == "templates"
    client.scene.clear()
    client.render(16, 12)
    assert client.info()["evaluation"] == "straight-line"
