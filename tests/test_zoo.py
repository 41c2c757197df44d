"""Zoo resolution: the local file first, else the Hub's real download path (served here on loopback)."""

import hashlib
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest

from tgdt import zoo

COMMIT = "0123456789abcdef0123456789abcdef01234567"


@pytest.fixture
def hub(tmp_path):
    """A minimal Hugging Face Hub on 127.0.0.1: GET/HEAD /<repo>/resolve/<revision>/<file>."""
    files = {}

    class Handler(BaseHTTPRequestHandler):
        def _send(self, body: bool):
            name = self.path.split("/resolve/", 1)[-1].split("/", 1)[-1]
            data = files.get(name)
            if data is None:
                self.send_response(404)
                self.send_header("X-Error-Code", "EntryNotFound")
                self.end_headers()
                return
            self.send_response(200)
            self.send_header("X-Repo-Commit", COMMIT)
            self.send_header("ETag", f'"{hashlib.sha256(data).hexdigest()}"')
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            if body:
                self.wfile.write(data)

        def do_HEAD(self):
            self._send(body=False)

        def do_GET(self):
            self._send(body=True)

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield {"url": f"http://127.0.0.1:{server.server_port}", "files": files}
    server.shutdown()


def _zoo(tmp_path, payload: bytes, monkeypatch):
    registry = {"files": {"behaviour/x/step_1": {"file": "behaviour/x/step_1.safetensors",
                                                 "sha256": hashlib.sha256(payload).hexdigest(), "family": "x"}},
                "datasets": {}}
    (tmp_path / "zoo").mkdir()
    (tmp_path / "zoo" / "registry.json").write_text(json.dumps(registry))
    monkeypatch.setenv("TGDT_ZOO", str(tmp_path / "zoo"))
    # huggingface_hub reads its environment once, at import: point its cache here directly
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path / "hf" / "hub"))
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", False)


def test_a_local_file_wins(tmp_path, monkeypatch):
    _zoo(tmp_path, b"weights", monkeypatch)
    (tmp_path / "zoo" / "behaviour" / "x").mkdir(parents=True)
    (tmp_path / "zoo" / "behaviour" / "x" / "step_1.safetensors").write_bytes(b"weights")
    monkeypatch.setenv("HF_ENDPOINT", "http://127.0.0.1:9")  # nothing listens: a download would fail
    assert zoo.resolve("behaviour/x/step_1").read_bytes() == b"weights"


def test_a_missing_file_is_fetched_from_the_hub_and_checked(tmp_path, monkeypatch, hub):
    _zoo(tmp_path, b"weights", monkeypatch)
    monkeypatch.setenv("HF_ENDPOINT", hub["url"])
    monkeypatch.setenv("TGDT_HUB_REPO", "tgdt/zoo-test")
    hub["files"]["behaviour/x/step_1.safetensors"] = b"weights"
    path = zoo.resolve("behaviour/x/step_1")
    assert path.read_bytes() == b"weights" and str(tmp_path / "hf") in str(path)


def test_a_tampered_download_is_refused(tmp_path, monkeypatch, hub):
    _zoo(tmp_path, b"weights", monkeypatch)
    monkeypatch.setenv("HF_ENDPOINT", hub["url"])
    monkeypatch.setenv("TGDT_HUB_REPO", "tgdt/zoo-test-2")
    hub["files"]["behaviour/x/step_1.safetensors"] = b"tampered"
    with pytest.raises(ValueError, match="has sha256 .* the registry says"):
        zoo.resolve("behaviour/x/step_1")


def test_an_unknown_name_lists_what_is_registered(tmp_path, monkeypatch):
    _zoo(tmp_path, b"weights", monkeypatch)
    with pytest.raises(ValueError, match="'nope' is not in the zoo registry; registered: behaviour/x/step_1"):
        zoo.resolve("nope")
