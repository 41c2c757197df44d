"""Pretrained folders (tgdt.model.hub) and the zoo's models: save, strict load, resolution, the CLI."""

import hashlib
import json
import re
import shutil

import pytest
import torch
from safetensors.torch import load_file, save_file

from tgdt import zoo
from tgdt.cli import main
from tgdt.model.lightning import TGDTModule
from tgdt.policy import TGDTPolicy
from tests.test_zoo import hub  # noqa: F401  (the loopback Hub fixture)

NAME = "cheetah_vel-expert"


@pytest.fixture(scope="module")
def folder(tiny_vel_ckpt, tmp_path_factory):
    out = tmp_path_factory.mktemp("pretrained")
    TGDTModule.from_checkpoint(tiny_vel_ckpt).save_pretrained(out)
    return out


def test_save_pretrained_writes_config_and_inference_weights_only(folder):
    config = json.loads((folder / "config.json").read_text())
    assert config["evaluation_context"]["benchmark"] == "cheetah_vel" and len(config["evaluation_context"]["state_mean"]) == 17
    assert config["evaluation_context"]["data_returns"] and config["text_encoder_identity"]["weights_sha256"]
    assert config["width"] == 16 and config["zero_shot_target"] == "data_mean"  # conf/cheetah_vel.yaml's
    weights = load_file(folder / "model.safetensors")
    assert not [k for k in weights if k.startswith(("model.encoders_m.", "text_encoder.model.")) or "queue" in k]
    assert "model.decoder_blocks.0.self_attn.qkv.weight" in weights or any(k.startswith("model.decoder_blocks.0.self_attn") for k in weights)
    assert not [k for k in weights if k.startswith("model.decoder_blocks.0.ffn")]  # shared FFN: stored once
    assert (folder / "README.md").exists()


def test_from_pretrained_acts_as_the_checkpoint(folder, tiny_vel_ckpt):
    module, loaded = TGDTModule.from_checkpoint(tiny_vel_ckpt), TGDTModule.from_pretrained(str(folder))
    assert not loaded.training
    a = module.zero_shot([2], episodes=2)["tasks"]["2"]["returns"]
    b = loaded.zero_shot([2], episodes=2)["tasks"]["2"]["returns"]
    assert a == b
    online = dict(loaded.model.encoders.named_parameters())
    assert all(torch.equal(p, online[n]) for n, p in loaded.model.encoders_m.named_parameters())


@pytest.mark.parametrize("damage, message", [
    ("drop", "missing"), ("extra", "unexpected"), ("shape", "is (3,)"), ("garbage", "not a readable safetensors"),
])
def test_loading_is_strict(folder, tmp_path, damage, message):
    bad = tmp_path / "bad"
    shutil.copytree(folder, bad)
    weights = load_file(bad / "model.safetensors")
    if damage == "drop":
        weights.pop("model.action_head.0.weight")
    elif damage == "extra":
        weights["model.surplus"] = torch.zeros(2)
    elif damage == "shape":
        weights["model.decoder_norm.weight"] = torch.zeros(3)
    if damage == "garbage":
        (bad / "model.safetensors").write_bytes(b"\x00" * 64)
    else:
        save_file(weights, bad / "model.safetensors")
    with pytest.raises(ValueError, match=re.escape(message)):
        TGDTModule.from_pretrained(str(bad))


def _registry(tmp_path, folder, monkeypatch, name=NAME):
    root = tmp_path / "zoo"
    files = {f: hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in ("config.json", "model.safetensors", "README.md")}
    entry = {"folder": f"tgdt/{name}", "files": files, "benchmark": "cheetah_vel", "quality": "expert",
             "trained_by": "tgdt fit ...", "zero_shot": {"mean": -1.0, "std": 0.5, "seeds": [0]}}
    root.mkdir()
    (root / "registry.json").write_text(json.dumps({"files": {}, "datasets": {}, "models": {name: entry}}))
    monkeypatch.setenv("TGDT_ZOO", str(root))
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path / "hf" / "hub"))
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", False)
    return root


def test_a_zoo_model_in_the_zoo_folder_loads_by_name(folder, tmp_path, monkeypatch, capsys):
    root = _registry(tmp_path, folder, monkeypatch)
    shutil.copytree(folder, root / "tgdt" / NAME)
    monkeypatch.setenv("HF_ENDPOINT", "http://127.0.0.1:9")  # nothing listens: no download may happen
    assert zoo.resolve_model(NAME) == root / "tgdt" / NAME
    policy = TGDTPolicy.from_pretrained(NAME, "Run forward at 1.0 m/s.", target_returns=-50)
    assert policy.act(torch.zeros(17).numpy()).shape == (6,)
    assert main(["zoo", "list"]) == 0 and NAME in capsys.readouterr().out
    out = tmp_path / "r.json"
    assert main(["test", "--model", f"zoo:{NAME}", "--episodes", "1", "--tasks", "2", "--output", str(out)]) == 0
    assert json.loads(out.read_text())["model"] == f"zoo:{NAME}"


def test_a_zoo_model_comes_from_the_hub_then_the_cache_then_offline(folder, tmp_path, monkeypatch, hub):  # noqa: F811
    _registry(tmp_path, folder, monkeypatch)
    monkeypatch.setenv("HF_ENDPOINT", hub["url"])
    monkeypatch.setenv("TGDT_HUB_REPO", "tgdt/zoo-models")
    for f in ("config.json", "model.safetensors", "README.md"):
        hub["files"][f"tgdt/{NAME}/{f}"] = (folder / f).read_bytes()
    fetched = zoo.resolve_model(NAME)
    assert str(tmp_path / "hf") in str(fetched)
    hub["files"].clear()  # the Hub forgets it: the cache still serves it, online and offline
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    assert zoo.resolve_model(NAME) == fetched
    assert TGDTModule.from_pretrained(NAME).evaluation_context["benchmark"] == "cheetah_vel"


def test_offline_and_not_cached_is_one_clear_line(folder, tmp_path, monkeypatch):
    _registry(tmp_path, folder, monkeypatch)
    from huggingface_hub import constants

    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", True)
    with pytest.raises(ValueError, match="nor the local Hugging Face cache"):
        zoo.resolve_model(NAME)


def test_a_tampered_or_truncated_model_file_is_refused(folder, tmp_path, monkeypatch, hub):  # noqa: F811
    root = _registry(tmp_path, folder, monkeypatch)
    shutil.copytree(folder, root / "tgdt" / NAME)
    data = (root / "tgdt" / NAME / "model.safetensors").read_bytes()
    (root / "tgdt" / NAME / "model.safetensors").write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match="model.safetensors has sha256 .*tampered or truncated"):
        zoo.resolve_model(NAME)
    shutil.rmtree(root / "tgdt")
    monkeypatch.setenv("HF_ENDPOINT", hub["url"])
    monkeypatch.setenv("TGDT_HUB_REPO", "tgdt/zoo-tampered")
    for f in ("config.json", "model.safetensors", "README.md"):
        hub["files"][f"tgdt/{NAME}/{f}"] = (folder / f).read_bytes()
    hub["files"][f"tgdt/{NAME}/config.json"] = b"{}"
    with pytest.raises(ValueError, match="config.json has sha256"):
        zoo.resolve_model(NAME)


def test_zoo_commands_refuse_an_unknown_model_in_one_line(folder, tmp_path, monkeypatch, capsys):
    _registry(tmp_path, folder, monkeypatch)
    for argv in (["zoo", "info", "nope"], ["test", "--model", "zoo:nope"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert f"'nope' is not a zoo model; zoo models: {NAME}" in err and len(err.splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", zoo.model_names())
def test_a_published_model_lands_within_its_cards_figures(name):
    """Re-evaluate each model of the shipped zoo briefly: 10 episodes of its first test task."""
    entry = zoo.model_entry(name)
    module = TGDTModule.from_pretrained(name)
    first = module.evaluation_suite().test_tasks[0]  # episode i of the first task resets with eval_seed + i
    task, card = str(first), entry["zero_shot"]["per_task"][str(first)]
    result = module.zero_shot([int(task)], episodes=10, seed=entry["zero_shot"]["eval_seed"])
    # the card's figure is over 50 episodes of the same initial states' sequence: the first 10 of
    # them vary by the episode std / sqrt(10); 4 of those is the noise allowed
    noise = 4 * card["published_seed_episode_std"] / 10**0.5 + 1e-3
    assert abs(result["mean_return"] - card["published_seed"]) <= noise


def test_a_cards_command_keeps_the_last_value_of_an_option_given_twice(tmp_path):
    """A continued run records its source's options and then its own; the card's command is what the CLI would do."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    from publish_model import _extra

    (tmp_path / "done.json").write_text(json.dumps(
        {"extra": " --model.text_angles true --model.dt_only_steps 200 --data.init_args.quality expert --model.dt_only_steps 600"}))
    assert _extra(tmp_path) == "--model.text_angles true --model.dt_only_steps 600 --data.init_args.quality expert"
    (tmp_path / "done.json").write_text(json.dumps({"extra": "--model.tbc false --data.init_args.val_tasks [3,14]"}))
    assert _extra(tmp_path) == "--model.tbc false --data.init_args.val_tasks [3,14]"


def test_seeds_that_finish_after_publishing_update_the_card_and_never_the_weights(tmp_path):
    """``publish_model.py --seeds-only``: the figures follow the finished seeds, the weights stay, other runs are refused."""
    import shutil
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    zoo_copy, runs = tmp_path / "zoo", tmp_path / "runs" / "cheetah_dir" / "full"
    shutil.copytree(root / "zoo", zoo_copy)
    shutil.copytree(root / "results" / "runs" / "quality_expert_weight_dt10" / "cheetah_dir" / "full", runs)  # cheetah_dir-expert's 3 seeds
    before = json.loads((zoo_copy / "registry.json").read_text())["models"]["cheetah_dir-expert"]
    weights = (zoo_copy / before["folder"] / "model.safetensors").read_bytes()

    def seeds_only(*args):
        return subprocess.run([sys.executable, str(root / "scripts" / "publish_model.py"), "--runs", str(runs),
                               "--zoo", str(zoo_copy), "--seeds-only", *args], capture_output=True, text=True)

    (runs / "seed2" / "done.json").unlink()  # seed 2 has not finished: two seeds' figures
    assert seeds_only().returncode == 0
    entry = json.loads((zoo_copy / "registry.json").read_text())["models"]["cheetah_dir-expert"]
    assert entry["zero_shot"]["seeds"] == [0, 1] and entry["zero_shot"]["mean"] != before["zero_shot"]["mean"]
    assert "seeds [0, 1]" in (zoo_copy / before["folder"] / "README.md").read_text()
    assert (zoo_copy / before["folder"] / "model.safetensors").read_bytes() == weights
    assert entry["files"]["model.safetensors"] == before["files"]["model.safetensors"]
    shutil.copy(root / "results" / "runs" / "quality_expert_weight_dt10" / "cheetah_dir" / "full" / "seed2" / "done.json", runs / "seed2")
    assert seeds_only().returncode == 0  # all three again: the registry's entry as shipped
    assert json.loads((zoo_copy / "registry.json").read_text())["models"]["cheetah_dir-expert"] == before
    refused = seeds_only("--seed", "1")  # seed 1 is not the published checkpoint
    assert refused.returncode != 0 and "not the runs it came from" in refused.stderr


# ---- sharded weights (a zoo file stays under the repository's limit for one file) ------------------
@pytest.fixture(scope="module")
def sharded(tiny_vel_ckpt, tmp_path_factory):
    out = tmp_path_factory.mktemp("sharded")
    TGDTModule.from_checkpoint(tiny_vel_ckpt).save_pretrained(out, max_shard_size=20_000)
    return out


def test_weights_over_the_shard_size_are_split_and_load_as_one_file(folder, sharded):
    from tgdt.model import hub

    files = hub.weight_files(sharded)
    assert files[0] == hub.INDEX and len(files) >= 3 and not (sharded / hub.WEIGHTS).exists()
    for f in files[1:]:  # a shard holds at most the size asked, unless one tensor alone is larger
        part = load_file(sharded / f)
        assert len(part) == 1 or sum(t.numel() * t.element_size() for t in part.values()) <= 20_000
    whole, parts = load_file(folder / hub.WEIGHTS), hub.read_weights(sharded)
    assert sorted(whole) == sorted(parts) and all(torch.equal(whole[k], parts[k]) for k in whole)
    a = TGDTModule.from_pretrained(str(folder)).zero_shot([2], episodes=2)["tasks"]["2"]["returns"]
    assert TGDTModule.from_pretrained(str(sharded)).zero_shot([2], episodes=2)["tasks"]["2"]["returns"] == a


@pytest.mark.parametrize("damage, message", [
    ("lose_shard", "not a readable safetensors file"), ("move_tensor", "does not match model.safetensors.index.json"),
    ("garbage_index", "not a readable safetensors index"), ("escape", "is not a .safetensors file name"),
    ("drop", "missing"),
])
def test_a_broken_sharded_folder_is_one_clear_line(sharded, tmp_path, damage, message):
    from tgdt.model import hub

    bad = tmp_path / "bad"
    shutil.copytree(sharded, bad)
    index = json.loads((bad / hub.INDEX).read_text())
    first, second = hub.weight_files(bad)[1:3]
    if damage == "lose_shard":
        (bad / second).unlink()
    elif damage == "move_tensor":  # the index says a tensor of the second shard is in the first
        name = next(k for k, f in index["weight_map"].items() if f == second)
        index["weight_map"][name] = first
    elif damage == "escape":
        index["weight_map"][next(iter(index["weight_map"]))] = "../model.safetensors"
    elif damage == "drop":  # a tensor gone from the index and its shard alike
        name = next(k for k, f in index["weight_map"].items() if f == second)
        del index["weight_map"][name]
        part = load_file(bad / second)
        part.pop(name)
        save_file(part, bad / second)
    if damage == "garbage_index":
        (bad / hub.INDEX).write_text("{not json")
    else:
        (bad / hub.INDEX).write_text(json.dumps(index))
    with pytest.raises(ValueError, match=re.escape(message)):
        TGDTModule.from_pretrained(str(bad))


def test_a_sharded_model_comes_from_the_hub_by_zoo_name_and_by_repo_id(sharded, tmp_path, monkeypatch, hub):  # noqa: F811
    from huggingface_hub import constants

    from tgdt.model import hub as tgdt_hub

    files = ["config.json", *tgdt_hub.weight_files(sharded), "README.md"]
    root = tmp_path / "zoo"
    root.mkdir()
    entry = {"folder": f"tgdt/{NAME}", "files": {f: hashlib.sha256((sharded / f).read_bytes()).hexdigest() for f in files}}
    (root / "registry.json").write_text(json.dumps({"files": {}, "datasets": {}, "models": {NAME: entry}}))
    monkeypatch.setenv("TGDT_ZOO", str(root))
    monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path / "hf" / "hub"))
    monkeypatch.setattr(constants, "HF_HUB_OFFLINE", False)
    monkeypatch.setenv("HF_ENDPOINT", hub["url"])
    monkeypatch.setenv("TGDT_HUB_REPO", "tgdt/zoo-sharded")
    for f in files:
        hub["files"][f"tgdt/{NAME}/{f}"] = (sharded / f).read_bytes()
    fetched = zoo.resolve_model(NAME)
    assert sorted(p.name for p in fetched.iterdir()) == sorted(files)
    expected = tgdt_hub.read_weights(sharded)
    by_name = tgdt_hub.inference_state_dict(TGDTModule.from_pretrained(NAME))
    assert all(torch.equal(by_name[k], expected[k]) for k in expected)
    # a Hub repo of its own (save_pretrained(..., push_to_hub=True)): the index, then the shards it names
    hub["files"].clear()
    for f in files:
        hub["files"][f] = (sharded / f).read_bytes()
    monkeypatch.setattr(constants, "ENDPOINT", hub["url"])
    monkeypatch.setattr(constants, "HUGGINGFACE_CO_URL_TEMPLATE", hub["url"] + "/{repo_id}/resolve/{revision}/{filename}")
    by_id = tgdt_hub.inference_state_dict(TGDTModule.from_pretrained("someone/tgdt-sharded"))
    assert all(torch.equal(by_id[k], expected[k]) for k in expected)


def test_publishing_shards_the_weights_and_swaps_the_folder_whole(tiny_vel_ckpt, tmp_path, monkeypatch):
    """``publish_model.py``: over the zoo's file limit the weights go in shards, all registered; no partial folder stays."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
    import publish_model

    from tgdt.model import hub as tgdt_hub

    runs = tmp_path / "runs" / "cheetah_vel" / "full"
    (runs / "seed0" / "version_0" / "checkpoints").mkdir(parents=True)
    shutil.copy(tiny_vel_ckpt, runs / "seed0" / "version_0" / "checkpoints" / "last.ckpt")
    root = tmp_path / "zoo"
    (root / "tgdt" / "cheetah_vel-expert").mkdir(parents=True)
    (root / "tgdt" / "cheetah_vel-expert" / "model.safetensors").write_bytes(b"an older single-file model")
    (root / "registry.json").write_text(json.dumps({"files": {}, "datasets": {"cheetah": {}}, "models": {}}))
    figures = {"episodes_per_task": 2, "eval_seed": 0, "seeds": [0], "published_seed": 0, "mean": -1.0, "std": 0.0,
               "published_seed_mean": -1.0, "per_task": {"2": {"mean": -1.0, "std": 0.0, "published_seed": -1.0,
                                                                "published_seed_episode_std": 0.0}}}
    monkeypatch.setattr(publish_model, "seed_figures", lambda *a: figures)  # the figures are not what is tested
    monkeypatch.setattr(zoo, "registry_version", lambda family: "test")
    monkeypatch.setattr(zoo, "MAX_FILE_BYTES", 20_000)
    publish_model.publish(runs, 0, root)
    folder = root / "tgdt" / "cheetah_vel-expert"
    entry = json.loads((root / "registry.json").read_text())["models"]["cheetah_vel-expert"]
    shards = tgdt_hub.weight_files(folder)
    assert shards[0] == tgdt_hub.INDEX and len(shards) >= 3
    assert sorted(entry["files"]) == sorted(["config.json", "README.md", *shards])
    assert sorted(p.name for p in folder.iterdir()) == sorted(entry["files"])  # the older model.safetensors is gone
    assert all(entry["files"][f] == hashlib.sha256((folder / f).read_bytes()).hexdigest() for f in entry["files"])
    assert sorted(p.name for p in (root / "tgdt").iterdir()) == ["cheetah_vel-expert"]  # no staging folder left
    assert f"`{tgdt_hub.INDEX}` and the {len(shards) - 1} shards" in (folder / "README.md").read_text()
