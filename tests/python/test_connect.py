"""connect(), the context manager, tokens, info(), catalogue() and error mapping."""

import inspect

import grpc
import pytest

import dfm
from conftest import ServerProcess, EMPTY_SCENE


def test_connect_returns_client_and_context_manager_closes(server):
    with dfm.connect(server.address) as client:
        assert isinstance(client, dfm.Client)
        assert client.info()["scene_revision"] >= 0
    with pytest.raises(RuntimeError, match="closed"):
        client.info()


def test_connect_without_server_is_unavailable():
    with pytest.raises(dfm.Unavailable) as e:
        dfm.connect("127.0.0.1:1", timeout=0.5)
    assert e.value.code == grpc.StatusCode.UNAVAILABLE
    assert "127.0.0.1:1" in str(e.value)
    assert "dfm-server --listen 127.0.0.1:1" in str(e.value), "says what to do"


@pytest.mark.parametrize("address, message", [
    ("localhost", "has no port"),
    ("127.0.0.1", "has no port"),
    ("::1", "has no port"),
    ("localhost:", "has no port"),
    ("localhost:http", "port must be a number"),
    ("localhost:70000", "port must be a number"),
    ("", "HOST:PORT"),
])
def test_a_malformed_address_is_refused_at_once(address, message):
    """No ten-second wait for an address that cannot work: a ValueError naming the fix."""
    with pytest.raises(ValueError, match=message):
        dfm.connect(address, timeout=30)


def test_info_reports_the_server(client):
    info = client.info()
    for key in ("version", "gl_renderer", "backend", "software", "viewer_count",
                "frame_stream_count", "scene_subscriber_count", "program_generation",
                "scene_revision", "frames_rendered", "last_compile_error", "last_compile_ms"):
        assert key in info
    assert info["version"]
    assert info["backend"] in ("egl-device", "egl-surfaceless", "osmesa")
    assert info["scene_revision"] == client.scene.revision
    before = info["frames_rendered"]
    client.scene.sphere()
    client.render(16, 12)
    assert client.info()["frames_rendered"] > before


def test_catalogue_matches_the_thesis_names(client):
    cat = client.catalogue()
    assert cat["sphere"].params["radius"].default == pytest.approx(1.0)
    assert cat["sphere"].category == "primitive"
    assert cat["box"].params["size"].components == 3
    assert cat["box"].params["exact"].type == "bool"
    assert set(cat["torus"].params) >= {"outer_radius", "inner_radius", "color"}
    assert set(cat["plane"].params) >= {"normal", "offset"}
    assert cat["rigid_transform"].params["rotation"].components == 4
    assert cat["difference"].min_children == 2
    assert cat["smooth_union"].params["radius"].min > 0
    assert "max_steps" in cat.render_settings
    assert cat.by_number[10].name == "sphere"


def test_kind_methods_are_documented(client):
    scene = client.scene
    for kind in ("sphere", "box", "cylinder", "cone", "torus", "plane", "union",
                 "intersection", "difference", "smooth_union", "rigid_transform",
                 "point_light"):
        assert callable(getattr(scene, kind)), kind
    sig = inspect.signature(scene.sphere)
    assert sig.parameters["radius"].default == pytest.approx(1.0)
    assert sig.parameters["radius"].kind == inspect.Parameter.KEYWORD_ONLY
    assert "radius" in scene.sphere.__doc__ and "[0.0001, 10000]" in scene.sphere.__doc__
    assert "children" in inspect.signature(scene.union).parameters
    assert "sphere" in type(scene).__doc__


def test_server_errors_carry_code_and_message(client):
    with pytest.raises(dfm.InvalidArgument) as e:
        client.scene.sphere(radius=-1)
    err = e.value
    assert isinstance(err, dfm.DfmError)
    assert err.code == grpc.StatusCode.INVALID_ARGUMENT
    assert "radius" in err.message and "-1" in err.message
    assert str(err) == err.message
    assert "INVALID_ARGUMENT" in repr(err)


@pytest.fixture(scope="module")
def token_server():
    s = ServerProcess("--scene", str(EMPTY_SCENE), "--token", "s3cret")
    yield s
    s.stop()


def test_token_is_required_and_checked(token_server):
    with pytest.raises(dfm.Unauthenticated) as e:
        dfm.connect(token_server.address)
    assert e.value.code == grpc.StatusCode.UNAUTHENTICATED
    assert e.value.message
    with pytest.raises(dfm.Unauthenticated):
        dfm.connect(token_server.address, token="wrong")
    with pytest.raises(dfm.Unauthenticated):
        dfm.connect(token_server.address, token="s3cre")  # a prefix is not the token


def test_right_token_works_for_unary_and_streaming_calls(token_server):
    with dfm.connect(token_server.address, token="s3cret") as client:
        sphere = client.scene.sphere(radius=1.5)
        assert client.distance([[6, 1, 0]])[0] == pytest.approx(4.5828, abs=1e-3)
        with client.events(timeout=20) as events:
            assert next(events).kind == "SNAPSHOT"
        with client.open_viewer(32, 24) as viewer:
            frames = viewer.frames(timeout=30)
            assert frames.get(30).width == 32
            frames.cancel()
        sphere.delete()
