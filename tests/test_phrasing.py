"""The phrasing grammar (tgdt.tasks.phrasing), text variety in training, and the held-out phrasings."""

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from tgdt.tasks import TaskStats, load_suite
from tgdt.tasks.phrasing import varied_description

from conftest import REPO, tiny_fit

HELD_OUT = Path(__file__).parent / "data" / "free_form.yaml"
BENCHMARKS = ("cheetah_dir", "cheetah_vel", "ant_dir", "ml10", "ml45")


def _samples(benchmark, task, n, seed=0):
    suite, rng = load_suite(benchmark), np.random.default_rng(seed)
    return [varied_description(suite, task, TaskStats(200, -28.0), -95.4 + i % 7, rng) for i in range(n)]


def test_the_grammar_is_repeatable_and_varies_what_people_vary():
    assert _samples("cheetah_vel", 23, 20, seed=3) == _samples("cheetah_vel", 23, 20, seed=3)
    texts = _samples("cheetah_vel", 23, 600)
    for unit in ("1.8 m/s", "1.80 m/s", "1.8 metres per second", "1.8 meters per second", "6.5 km/h",
                 "one point eight metres per second"):
        assert any(unit in t for t in texts), unit
    assert any("return" not in t and "score" not in t for t in texts)  # no return clause at all
    assert any(t.startswith(("This trajectory", "Aim for", "The return", "Target return", "Good runs", "The robot", "You control",
                             "This uses", "Episodes", "An episode", "It runs", "The expected", "Typical")) for t in texts)
    assert len(set(texts)) > 300
    ant = _samples("ant_dir", 23, 300)  # 51.8 degrees -> "50 degrees" at the paper's rounding
    assert any("50 degrees" in t for t in ant) and any("50°" in t for t in ant)
    suite = load_suite("ant_dir")  # a task whose angle rounds to a compass point gets the compass word too
    compass = next(t for t in suite.task_ids if round(np.degrees(suite.parameters[t]) / 5) * 5 % 45 == 0)
    word = ["east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east"][
        round(np.degrees(suite.parameters[compass]) / 5) * 5 % 360 // 45]
    assert any(f"the {word}" in t for t in _samples("ant_dir", compass, 300))
    back = _samples("cheetah_dir", 1, 100)
    assert all("forward" not in t and "ahead" not in t for t in back)


def test_the_held_out_phrasings_cover_every_test_task_and_the_grammar_never_writes_one():
    held = OmegaConf.to_container(OmegaConf.load(HELD_OUT))
    generated = set()
    for benchmark in BENCHMARKS:
        suite = load_suite(benchmark)
        assert set(held[benchmark]) == set(suite.test_tasks), benchmark
        for task in suite.test_tasks:
            assert len(held[benchmark][task]) >= 3
            generated.update(_samples(benchmark, task, 2500, seed=task))
    assert len(generated) > 10_000
    sentences = {s for t in generated for s in t.split(". ")}
    for benchmark, tasks in held.items():
        for task, texts in tasks.items():
            for text in texts:
                assert text not in generated and text.rstrip(".") not in sentences, (benchmark, task, text)


def test_text_variety_makes_whole_trajectory_draws_read_grammar_sentences(tiny_vel):
    from tgdt.data.datamodule import CheetahVelDataModule

    def stream(variety):
        data = CheetahVelDataModule(quality="expert", context_length=5, batch_size=8, steps_per_epoch=4,
                                    segments_per_trajectory=2, data_root=str(tiny_vel), collect_missing=False,
                                    text_variety=variety, text_variants=3)
        data.setup("fit")
        return data, list(data._stream())

    data, samples = stream(1.0)
    variants = data.text_variants()
    for a, b in zip(samples[::2], samples[1::2]):  # the two segments of one draw read the same sentence
        assert a["description"] == b["description"]
        assert a["description"] in variants[a["task"]][[e.episode_return for e in data.train_episodes[a["task"]]].index(a["episode_return"])]
    assert set(data.descriptions()) >= {x for per_task in variants.values() for per in per_task for x in per}
    template, samples = stream(0.0)
    assert all(s["description"].startswith("This is the Cheetah-vel task") for s in samples)
    _, mixed = stream(0.5)
    share = np.mean([not s["description"].startswith("This is the") for s in mixed])
    assert 0.1 < share < 0.9


def _quotes_a_return(text, *returns):
    """Whether ``text`` states one of ``returns``: as "-95.4", "minus 95.4" or whole ("about -95")."""
    import math

    return any(str(n) in text for x in returns for n in (math.floor(abs(x)), math.floor(abs(x) + 0.5)))


def test_return_free_reads_the_same_grammar_draws_without_their_return_figures(tiny_vel):
    """data.return_free: that share of the grammar draws reads its sentence with the return clauses
    dropped; the templated draws keep theirs, and the texts are cached with the rest."""
    from tgdt.data.datamodule import CheetahVelDataModule

    def stream(free, variety=1.0):
        data = CheetahVelDataModule(quality="expert", context_length=5, batch_size=8, steps_per_epoch=8,
                                    data_root=str(tiny_vel), collect_missing=False, text_variety=variety,
                                    text_variants=3, text_grammar="v2", return_free=free)
        data.setup("fit")
        return data, list(data._stream())

    def figures(data, s):  # does the sample's text quote its trajectory's or its task's typical return?
        return _quotes_a_return(s["description"], s["episode_return"], data.train_stats[s["task"]]["expected_return"])

    data, samples = stream(0.0)
    assert np.mean([figures(data, s) for s in samples]) > 0.6  # the grammar quotes a return in most sentences
    data, samples = stream(1.0)
    free = data.text_variants(returns=False)
    assert not any(figures(data, s) for s in samples)
    for s in samples:
        index = [e.episode_return for e in data.train_episodes[s["task"]]].index(s["episode_return"])
        assert s["description"] in free[s["task"]][index]
    assert free != data.text_variants()
    assert set(data.descriptions()) >= {x for per_task in free.values() for per in per_task for x in per}
    data, mixed = stream(0.5)
    assert 0.2 < np.mean([not figures(data, s) for s in mixed]) < 0.8
    data, templated = stream(1.0, variety=0.5)  # the paper's template keeps its figures
    assert all(figures(data, s) for s in templated if s["description"].startswith("This is the Cheetah-vel task"))


@pytest.mark.parametrize("free, variety, message", [(1.5, 0.5, r"return_free must be a share in \[0, 1\]"),
                                                    ("half", 0.5, r"return_free must be a share in \[0, 1\]"),
                                                    (0.5, 0.0, r"return_free 0.5 needs text_variety > 0")])
def test_return_free_refuses_a_bad_share_in_one_line(free, variety, message):
    from tgdt.data.datamodule import CheetahVelDataModule

    with pytest.raises(ValueError, match=message):
        CheetahVelDataModule(text_variety=variety, return_free=free, collect_missing=False)


@pytest.mark.parametrize("value", [1.5, -0.1, "some"])
def test_text_variety_refuses_a_share_outside_0_1(value):
    from tgdt.data.datamodule import CheetahVelDataModule

    with pytest.raises(ValueError, match=r"text_variety must be a share in \[0, 1\]"):
        CheetahVelDataModule(text_variety=value, collect_missing=False)


def test_free_form_eval_scores_a_val_split_checkpoint_on_validation_phrasings_and_grammar(tiny_vel, tmp_path, monkeypatch):
    """A tuning checkpoint (val_tasks) is scored on its held-out training tasks with the validation
    phrasings (tgdt/tasks/val_phrasings.yaml) and grammar sentences, into a tuning file: the test tasks'
    held-out phrasings are never used for it."""
    import json
    import sys

    import yaml

    from tgdt.cli import main

    seed = tmp_path / "runs" / "cheetah_vel" / "full" / "seed0"
    assert main(tiny_fit("cheetah_vel", tiny_vel, seed, "--data.init_args.val_tasks", "[4,12]", "--trainer.max_steps", "2",
                         "--trainer.check_val_every_n_epoch", "100")) == 0
    (seed / "done.json").write_text("{}")
    sys.path.insert(0, str(REPO / "scripts"))
    import free_form_eval

    phrased = []
    real = free_form_eval._phrased
    monkeypatch.setattr(free_form_eval, "_phrased", lambda module, suite, templated, of, episodes:
                        phrased.append(of) or real(module, suite, templated, of, episodes))
    out = tmp_path / "variety.json"
    argv = ["free_form_eval.py", "--runs", str(seed.parents[1]), "--episodes", "4", "--text_off", "none"]
    for refused in ([], ["--grammar"], ["--grammar", "--out", str(out), "--readme"]):  # the reporting files: one line
        sys.argv = argv + refused
        with pytest.raises(SystemExit, match="trained with val_tasks"):
            free_form_eval.main()
    assert not out.exists()
    sys.argv = argv + ["--grammar", "--out", str(out), "--name", "tiny"]
    free_form_eval.main()
    entry = json.loads(out.read_text())["tiny"]
    assert entry["tasks"] == "val_tasks" and "free_form" in entry and "grammar" in entry
    assert entry["free_form_phrasings"] == "tgdt/tasks/val_phrasings.yaml"
    # the model options the tiny fit changed from conf/cheetah_vel.yaml are recorded; evaluation ones are not
    assert entry["model_options"] == {"dt_only_steps": 0, "layers": 1, "tbm_anchors": 2, "warmup_steps": 2, "width": 16}
    validation = yaml.safe_load((REPO / "tgdt/tasks/val_phrasings.yaml").read_text(encoding="utf-8"))["cheetah_vel"]
    assert phrased[0] == {4: validation[4], 12: validation[12]}  # the validation set, not the test tasks' held-out one
    [run] = entry["seeds"].values()
    assert set(run["templated"]["per_task"]) == set(run["grammar"]["per_task"]) == set(run["free_form"]["per_task"]) == {"4", "12"}
    assert "| tiny | 1 |" in out.with_suffix(".md").read_text()

    # another machine's runs/ holds only seed1: --keep_scored keeps seed0's scores, made with the same settings
    import shutil

    other = tmp_path / "other" / "cheetah_vel" / "full"
    shutil.copytree(seed, other / "seed1")
    sys.argv = ["free_form_eval.py", "--runs", str(other.parent), "--episodes", "4", "--text_off", "none",
                "--grammar", "--out", str(out), "--name", "tiny"]
    free_form_eval.main()
    assert set(json.loads(out.read_text())["tiny"]["seeds"]) == {"seed1"}  # without the flag, only what is here
    out.write_text(json.dumps({"tiny": entry}))
    sys.argv += ["--keep_scored"]
    free_form_eval.main()
    kept = json.loads(out.read_text())["tiny"]
    assert set(kept["seeds"]) == {"seed0", "seed1"} and kept["seeds"]["seed0"] == entry["seeds"]["seed0"]
    assert "| tiny | 2 |" in out.with_suffix(".md").read_text()
    out.write_text(json.dumps({"tiny": {**entry, "model_options": {**entry["model_options"], "goal_weight": 1.0}}}))
    with pytest.raises(SystemExit, match="scored with other settings"):  # a goal-loss run's scores are not kept
        free_form_eval.main()
    out.write_text(json.dumps({"tiny": entry}))
    sys.argv[sys.argv.index("--episodes") + 1] = "3"  # scored with other settings: refused, the file unchanged
    with pytest.raises(SystemExit, match="scored with other settings"):
        free_form_eval.main()
    assert json.loads(out.read_text()) == {"tiny": entry}
    shutil.rmtree(other / "seed1" / "version_0" / "checkpoints")
    with pytest.raises(SystemExit, match="no finished seed with a checkpoint"):
        free_form_eval.main()


def test_free_form_retrieval_places_templated_texts_near_their_goal_and_scores_every_phrasing(tmp_path, monkeypatch):
    """scripts/free_form_retrieval.py on the zoo's Cheetah-vel model: every test task's templated text and
    held-out phrasings, matched in both spaces; the trained space puts the templated ones near their
    goal (far nearer than a random training task); a benchmark without a numeric goal is refused."""
    import json
    import sys

    import yaml

    monkeypatch.syspath_prepend(str(REPO / "scripts"))
    import free_form_retrieval

    out = tmp_path / "retrieval.json"
    monkeypatch.setattr(sys, "argv", ["free_form_retrieval.py", "--models", "cheetah_vel-medium", "--out", str(out)])
    free_form_retrieval.main()
    result = json.loads(out.read_text())["models"]["cheetah_vel-medium"]
    held_out = yaml.safe_load((REPO / "tests" / "data" / "free_form.yaml").read_text())["cheetah_vel"]
    rows = result["texts"]
    assert sorted({r["task"] for r in rows}) == sorted(held_out)
    assert len(rows) == sum(1 + len(v) for v in held_out.values())
    error = result["mean_error"]
    assert error["templated/trained"] < 0.25 * error["chance"]
    first = next(r for r in rows if r["kind"] == "templated")
    assert first["trained"]["error"] == pytest.approx(abs(first["trained"]["goal"] - first["goal"]))

    monkeypatch.setattr(sys, "argv", ["free_form_retrieval.py", "--models", "cheetah_dir-medium", "--out", str(out)])
    with pytest.raises(SystemExit, match="'cheetah_dir' has no numeric goal"):
        free_form_retrieval.main()


def test_free_form_retrieval_refuses_a_val_split_checkpoint(tiny_vel, tmp_path, monkeypatch):
    """The held-out phrasings cover the test tasks: a val_tasks checkpoint gets one line, and nothing is written."""
    import sys

    from tgdt.cli import main

    run = tmp_path / "run"
    assert main(tiny_fit("cheetah_vel", tiny_vel, run, "--data.init_args.val_tasks", "[4,12]", "--trainer.max_steps", "2",
                         "--trainer.check_val_every_n_epoch", "100")) == 0
    [ckpt] = run.glob("**/last.ckpt")
    monkeypatch.syspath_prepend(str(REPO / "scripts"))
    import free_form_retrieval

    out = tmp_path / "retrieval.json"
    monkeypatch.setattr(sys, "argv", ["free_form_retrieval.py", "--models", str(ckpt), "--out", str(out)])
    with pytest.raises(SystemExit, match="trained with val_tasks; the held-out phrasings cover the test tasks only"):
        free_form_retrieval.main()
    assert not out.exists()


def test_text_grammar_chooses_the_grammar_of_the_training_sentences(tiny_vel):
    from tgdt.data.datamodule import CheetahVelDataModule
    from tgdt.tasks.phrasing import varied_description

    def variants(grammar):
        data = CheetahVelDataModule(quality="expert", context_length=5, batch_size=8, steps_per_epoch=4,
                                    data_root=str(tiny_vel), collect_missing=False, text_variety=1.0, text_variants=2,
                                    text_grammar=grammar)
        data.setup("fit")
        return data, data.text_variants()

    data, v2 = variants("v2")
    task = next(iter(v2))
    episode = data.train_episodes[task][0]
    assert v2[task][0] == [varied_description(data.suite, task, TaskStats(**data.train_stats[task]), episode.episode_return,
                                              np.random.default_rng([0, task, 0, v]), grammar="v2") for v in range(2)]
    _, v1 = variants("v1")
    assert v1[task][0] != v2[task][0]
    assert set(data.descriptions()) >= {x for per in v2[task] for x in per}  # cached with the templates


@pytest.mark.parametrize("bad", ["v3", "", None])
def test_text_grammar_refuses_an_unknown_grammar_in_one_line(bad):
    from tgdt.data.datamodule import CheetahVelDataModule

    with pytest.raises(ValueError, match=r"text_grammar must be one of v1, v2, got"):
        CheetahVelDataModule(text_grammar=bad, collect_missing=False)


VALIDATION = REPO / "tgdt" / "tasks" / "val_phrasings.yaml"
VAL_SPLITS = {"cheetah_vel": [4, 12, 20, 30, 37], "ant_dir": [3, 14, 27, 35, 46]}  # conf/README.md's val_tasks


@pytest.mark.parametrize("grammar", ["v1", "v2"])
def test_the_validation_phrasings_cover_the_val_splits_and_are_neither_held_out_nor_grammar(grammar):
    """tgdt/tasks/val_phrasings.yaml: free-form sentences for the val_tasks splits' training tasks (choices are
    made on them), none among the test tasks' held-out phrasings, none written by either grammar."""
    import sys

    import yaml

    sys.path.insert(0, str(REPO / "scripts"))
    import text_probe

    assert text_probe.VAL_TASKS == VAL_SPLITS
    validation = yaml.safe_load(VALIDATION.read_text(encoding="utf-8"))
    held = {x.lower() for tasks in OmegaConf.to_container(OmegaConf.load(HELD_OUT)).values() for texts in tasks.values()
            for x in texts}
    for benchmark, tasks in VAL_SPLITS.items():
        suite = load_suite(benchmark)
        assert sorted(validation[benchmark]) == tasks and set(tasks) <= set(suite.train_tasks)
        generated = set()
        for task in tasks:
            rng = np.random.default_rng(task)
            generated |= {varied_description(suite, task, TaskStats(200, -28.0), -95.4 + i % 7, rng, grammar=grammar,
                                             returns=i % 4 != 0).lower()  # a quarter without returns (data.return_free)
                          for i in range(1000)}
        sentences = {s for t in generated for s in t.split(". ")}
        for task, texts in validation[benchmark].items():
            assert len(texts) >= 6, (benchmark, task)
            for text in texts:
                assert text.lower() not in held and text.lower() not in generated, (benchmark, task, text)
                assert text.lower().rstrip(".") not in sentences, (benchmark, task, text)


def test_text_probe_reads_the_goal_of_its_training_texts_far_better_than_chance(tmp_path):
    """scripts/text_probe.py at a tiny budget: every set scored, the JSON written; the reader fits its own
    training texts well below chance (a reader that learned nothing sits at chance)."""
    import json
    import sys

    sys.path.insert(0, str(REPO / "scripts"))
    import text_probe

    out = tmp_path / "probe.json"
    result = text_probe.main(["--benchmark", "cheetah_vel", "--seeds", "0", "--per_task", "4", "--steps", "300",
                              "--out", str(out)])
    assert json.loads(out.read_text()) == json.loads(json.dumps(result))
    errors = result["mean_abs_error"]
    assert set(errors) == {"train", "val templated", "val grammar", "val phrasings"}
    assert errors["train"]["reader"] < 0.5 * result["chance"]
    assert len(result["runs"][0]["per phrasing"]) == 30
