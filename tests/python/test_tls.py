"""TLS, token files and the refusals around them, against real dfm-server processes.

A self-signed certificate for 127.0.0.1 and localhost is made with openssl for the
module; the servers are started with --tls-cert/--tls-key.
"""

import os
import shutil
import subprocess
import time

import grpc
import pytest

import dfm
from conftest import CAMERA, EMPTY_SCENE, ServerProcess, server_binary

TOKEN = "tls-s3cret"


def make_cert(directory, name, subject_alt_name="DNS:localhost,IP:127.0.0.1"):
    """A self-signed RSA certificate and its key, as the README tells users to make them."""
    cert, key = directory / f"{name}.pem", directory / f"{name}.key"
    openssl = shutil.which("openssl")
    assert openssl, "openssl is needed to make the test's certificate (scripts/setup.sh)"
    subprocess.run([openssl, "req", "-x509", "-newkey", "rsa:2048", "-nodes",
                    "-keyout", str(key), "-out", str(cert), "-days", "2",
                    "-subj", "/CN=dfm-test", "-addext", f"subjectAltName={subject_alt_name}"],
                   check=True, capture_output=True)
    return cert, key


@pytest.fixture(scope="module")
def certs(tmp_path_factory):
    directory = tmp_path_factory.mktemp("tls")
    cert, key = make_cert(directory, "server")
    other, _ = make_cert(directory, "other")  # a certificate the server does not hold
    token_file = directory / "token"
    token_file.write_text(TOKEN + "\n")
    return {"cert": cert, "key": key, "other": other, "token_file": token_file}


@pytest.fixture(scope="module")
def tls_server(certs):
    """A TLS server whose token comes from a file (the way the README recommends)."""
    s = ServerProcess("--scene", str(EMPTY_SCENE), "--tls-cert", str(certs["cert"]),
                      "--tls-key", str(certs["key"]), "--token-file", str(certs["token_file"]))
    yield s
    s.stop()


def test_tls_connection_edits_and_renders(tls_server, certs):
    with dfm.connect(tls_server.address, token=TOKEN, ca_cert=certs["cert"],
                     timeout=30) as client:
        before = client.scene.revision
        sphere = client.scene.sphere(radius=1.0)
        assert client.scene.revision > before
        assert client.distance([[3, 0, 0]])[0] == pytest.approx(2.0, abs=1e-3)
        image = client.render(32, 24, CAMERA)
        assert image.shape == (24, 32, 3)
        # The sphere covers the middle of the image: it is lit, unlike the background
        # corner, so the render really went through the TLS channel with the edit.
        assert abs(int(image[12, 16].sum()) - int(image[0, 0].sum())) > 30
        sphere.delete()
    assert "serving TLS" in tls_server.stderr_text()
    assert "warning: --token" not in tls_server.stderr_text(), "a token file gives no warning"


def test_a_plaintext_client_of_a_tls_server_is_told_to_pass_ca_cert(tls_server):
    started = time.monotonic()
    with pytest.raises(dfm.Unavailable) as e:
        dfm.connect(tls_server.address, token=TOKEN, timeout=30)
    message = str(e.value)
    assert "speaks TLS" in message and "ca_cert" in message, message
    assert tls_server.address in message
    # Told at the first failed handshake, not after the whole timeout of 30 s. (A bound
    # against a hang, far above any handshake: not a speed assertion.)
    assert time.monotonic() - started < 25
    assert tls_server.alive()


def test_a_tls_client_of_a_plaintext_server_is_told_it_does_not_speak_tls(server, certs):
    with pytest.raises(dfm.Unavailable) as e:
        dfm.connect(server.address, ca_cert=certs["cert"], timeout=30)
    assert "does not speak TLS" in str(e.value), str(e.value)


def test_a_certificate_that_does_not_verify_is_named(tls_server, certs):
    with pytest.raises(dfm.Unavailable) as e:
        dfm.connect(tls_server.address, token=TOKEN, ca_cert=certs["other"], timeout=30)
    message = str(e.value)
    assert "does not verify" in message and "other.pem" in message, message


def test_ca_cert_that_is_not_a_certificate_is_refused_before_connecting(tls_server, certs):
    with pytest.raises(ValueError, match="cannot read"):
        dfm.connect(tls_server.address, ca_cert=certs["cert"].parent / "missing.pem")
    with pytest.raises(ValueError, match="no PEM certificate"):
        dfm.connect(tls_server.address, ca_cert=certs["token_file"])


def test_missing_and_wrong_tokens_get_different_messages(tls_server, certs):
    with pytest.raises(dfm.Unauthenticated) as missing:
        dfm.connect(tls_server.address, ca_cert=certs["cert"], timeout=30)
    with pytest.raises(dfm.Unauthenticated) as wrong:
        dfm.connect(tls_server.address, token="not-it", ca_cert=certs["cert"], timeout=30)
    assert missing.value.code == wrong.value.code == grpc.StatusCode.UNAUTHENTICATED
    assert "sent none" in missing.value.message
    assert "is not this server's token" in wrong.value.message
    assert missing.value.message != wrong.value.message
    assert TOKEN not in wrong.value.message and "not-it" not in wrong.value.message


def test_token_file_keeps_the_token_out_of_the_command_line(tls_server, certs):
    """The token-file server admits the file's first line (its newline is not part of it);
    the token itself appears nowhere in the server's argv (what ps shows)."""
    with dfm.connect(tls_server.address, token=TOKEN, ca_cert=certs["cert"],
                     timeout=30) as client:
        assert client.info()["scene_revision"] >= 0
    with open(f"/proc/{tls_server.proc.pid}/cmdline", "rb") as f:
        assert TOKEN.encode() not in f.read()


def test_token_from_the_environment(certs):
    """DFM_TOKEN is the other way to keep the token out of ps (plaintext on loopback)."""
    env = dict(os.environ, DFM_TOKEN="from-env")
    proc = subprocess.Popen([str(server_binary()), "--listen", "127.0.0.1:0", "--no-state",
                             "--scene", str(EMPTY_SCENE)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, env=env)
    try:
        line = proc.stdout.readline().decode()
        assert "listening on " in line, line + proc.stderr.read().decode()
        address = line.split("listening on ")[1].strip()
        with dfm.connect(address, token="from-env", timeout=30) as client:
            assert client.info()["scene_revision"] >= 0
        with pytest.raises(dfm.Unauthenticated, match="is not this server's token"):
            dfm.connect(address, token="other", timeout=30)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def test_token_on_the_command_line_warns(certs):
    s = ServerProcess("--scene", str(EMPTY_SCENE), "--token", "visible")
    try:
        with dfm.connect(s.address, token="visible", timeout=30) as client:
            assert client.info()["scene_revision"] >= 0
        text = s.stderr_text()
        assert "warning: --token" in text and "--token-file" in text, text
    finally:
        s.stop()


def run_refused(*args, env=None):
    """Runs dfm-server with ``args`` expecting it to refuse to start; its stderr."""
    result = subprocess.run([str(server_binary()), "--no-state", *args], capture_output=True,
                            stdin=subprocess.DEVNULL, timeout=60,
                            env=env if env is not None else {
                                k: v for k, v in os.environ.items() if k != "DFM_TOKEN"})
    assert result.returncode == 2, (result.returncode, result.stderr)
    assert b"listening on" not in result.stdout
    return result.stderr.decode()


def test_off_loopback_without_tls_refuses_to_start(certs):
    text = run_refused("--listen", "0.0.0.0:0", "--token-file", str(certs["token_file"]))
    assert "not loopback" in text and "TLS" in text and "--insecure" in text, text
    assert "SSH tunnel" in text, text


def test_off_loopback_without_a_token_refuses_to_start_even_with_tls(certs):
    text = run_refused("--listen", "0.0.0.0:0", "--tls-cert", str(certs["cert"]),
                       "--tls-key", str(certs["key"]))
    assert "without a token" in text, text


def test_off_loopback_with_insecure_starts_and_warns(certs):
    s = ServerProcess("--listen", "0.0.0.0:0", "--insecure",
                      "--token-file", str(certs["token_file"]))
    try:
        port = s.address.rsplit(":", 1)[1]
        with dfm.connect(f"127.0.0.1:{port}", token=TOKEN, timeout=30) as client:
            assert client.info()["scene_revision"] >= 0
        assert "clear text" in s.stderr_text()
    finally:
        s.stop()


def test_off_loopback_with_tls_and_token_starts(certs):
    s = ServerProcess("--listen", "0.0.0.0:0", "--tls-cert", str(certs["cert"]),
                      "--tls-key", str(certs["key"]), "--token-file", str(certs["token_file"]))
    try:
        port = s.address.rsplit(":", 1)[1]
        with dfm.connect(f"127.0.0.1:{port}", token=TOKEN, ca_cert=certs["cert"],
                         timeout=30) as client:
            assert client.info()["scene_revision"] >= 0
    finally:
        s.stop()


@pytest.mark.parametrize("args, message", [
    (["--tls-cert", "CERT"], "go together"),
    (["--tls-key", "KEY"], "go together"),
    (["--tls-cert", "MISSING", "--tls-key", "KEY"], "cannot read"),
    (["--tls-cert", "KEY", "--tls-key", "KEY"], "holds no PEM certificate"),
    (["--tls-cert", "CERT", "--tls-key", "CERT"], "holds no PEM private key"),
    (["--token-file", "MISSING"], "cannot read"),
    (["--token-file", "EMPTY"], "first line is empty"),
])
def test_bad_tls_and_token_files_are_named(certs, tmp_path, args, message):
    empty = tmp_path / "empty"
    empty.write_text("\n")
    names = {"CERT": str(certs["cert"]), "KEY": str(certs["key"]),
             "MISSING": str(tmp_path / "missing"), "EMPTY": str(empty)}
    text = run_refused("--listen", "127.0.0.1:0", *[names.get(a, a) for a in args])
    assert message in text, text


def test_a_key_of_another_certificate_is_refused_at_start(certs, tmp_path):
    other_cert, other_key = make_cert(tmp_path, "third")
    result = subprocess.run([str(server_binary()), "--no-state", "--listen", "127.0.0.1:0",
                             "--tls-cert", str(other_cert), "--tls-key", str(certs["key"])],
                            capture_output=True, stdin=subprocess.DEVNULL, timeout=60)
    assert result.returncode == 1, result.stderr
    assert b"listening on" not in result.stdout
    assert b"does the key belong to the certificate?" in result.stderr, result.stderr


def test_every_method_tells_a_missing_token_from_a_wrong_one(tls_server, certs):
    """The token check runs before each handler, streams included, with both messages."""
    from dfm._stubs import pb
    service = pb.DESCRIPTOR.services_by_name["Modeler"]
    credentials = grpc.ssl_channel_credentials(root_certificates=certs["cert"].read_bytes())
    with grpc.secure_channel(tls_server.address, credentials) as channel:
        for method in service.methods:
            path = f"/{service.full_name}/{method.name}"
            make = channel.unary_stream if method.server_streaming else channel.unary_unary
            call = make(path, request_serializer=None, response_deserializer=None)
            for metadata, expected in ((None, "sent none"),
                                       ((("dfm-token", "wrong"),), "is not this server's token")):
                with pytest.raises(grpc.RpcError) as e:
                    reply = call(b"", timeout=30, metadata=metadata)
                    if method.server_streaming:
                        list(reply)
                assert e.value.code() == grpc.StatusCode.UNAUTHENTICATED, method.name
                assert expected in e.value.details(), (method.name, e.value.details())
