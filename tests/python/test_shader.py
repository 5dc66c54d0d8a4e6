"""The shader panel from Python: client.shader(), set_custom_shader, regenerate_shader."""

import time

import pytest

import dfm
from conftest import CAMERA, EMPTY_SCENE, ServerProcess


@pytest.fixture(scope="module")
def custom_server():
    s = ServerProcess("--scene", str(EMPTY_SCENE), "--allow-custom-shaders")
    yield s
    s.stop()


@pytest.fixture
def custom_client(custom_server):
    with dfm.connect(custom_server.address, timeout=30) as c:
        c.load(EMPTY_SCENE)
        c.scene.sphere(radius=1.0)
        c.regenerate_shader()
        yield c


def _settled_shader(client) -> dfm.ShaderInfo:
    """The shader once the server compiled the newest scene (frames show it)."""
    revision = client.info()["scene_revision"]
    with client.open_viewer(32, 24) as viewer:
        for frame in viewer.frames(timeout=30):
            if frame.scene_revision >= revision:
                break
    return client.shader()


def test_custom_shaders_are_refused_without_the_flag(client):
    info = client.shader()
    assert not info.custom_allowed and not info.custom_active
    assert "void main()" in info.generated_source
    with pytest.raises(dfm.PermissionDenied, match="--allow-custom-shaders"):
        client.set_custom_shader(info.generated_source)
    assert not client.shader().custom_active


def test_a_custom_shader_changes_the_picture_and_errors_come_back_by_line(custom_client):
    info = _settled_shader(custom_client)
    assert info.custom_allowed and info.loop_cap > 0 and info.frame_budget_ms > 0
    plain = custom_client.render(64, 48, CAMERA)
    sky = "o_color = vec4(pow(background, vec3(1.0 / 2.2)), 1.0);"
    assert sky in info.generated_source
    green = info.generated_source.replace(sky, "o_color = vec4(0.0, 1.0, 0.0, 1.0);")
    result = custom_client.set_custom_shader(green, info.topology_revision)
    assert result.shader.custom_active
    image = custom_client.render(64, 48, CAMERA)
    assert tuple(image[0, 0]) == (0, 255, 0) and tuple(plain[0, 0]) != (0, 255, 0)
    # The sphere in the middle is still drawn by the scene's code.
    assert tuple(image[24, 32]) == tuple(plain[24, 32])

    lines = green.split("\n")
    main = next(i for i, line in enumerate(lines) if "void main()" in line)
    lines.insert(main + 1, "  float broken_ = no_such_variable_;")
    with pytest.raises(dfm.ShaderCompileError) as err:
        custom_client.set_custom_shader("\n".join(lines))
    errors = [d for d in err.value.diagnostics if d.severity == "error"]
    assert errors and errors[0].line == main + 2, err.value.log
    assert "no_such_variable_" in errors[0].message
    # The green shader keeps serving.
    assert custom_client.shader().custom_source == green
    assert tuple(custom_client.render(64, 48, CAMERA)[0, 0]) == (0, 255, 0)

    restored = custom_client.regenerate_shader()
    assert not restored.custom_active
    assert tuple(custom_client.render(64, 48, CAMERA)[0, 0]) == tuple(plain[0, 0])


def test_a_topology_edit_replaces_the_custom_shader_with_an_event(custom_client):
    info = _settled_shader(custom_client)
    events = custom_client.events(timeout=10)
    custom_client.set_custom_shader(info.generated_source, info.topology_revision)
    custom_client.scene.box(size=(1, 1, 1))
    kinds = []
    for event in events:
        kinds.append(event.kind)
        if event.kind == "SHADER_CHANGED" and "replaced" in event.message:
            break
    else:
        pytest.fail(f"no SHADER_CHANGED for the topology edit; saw {kinds}")
    events.cancel()
    assert not custom_client.shader().custom_active
    with pytest.raises(dfm.FailedPrecondition, match="fetch"):
        custom_client.set_custom_shader(info.generated_source, info.topology_revision)
