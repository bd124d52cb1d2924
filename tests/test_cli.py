"""The ``giga`` command end to end: the no-argument run, config errors, experiments, sweeps."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest
from cli_helpers import NO_MAP, ORACLE, SMALL, read_metrics, run_cli

REPO = Path(__file__).resolve().parents[1]
EXPERIMENTS = sorted(p.stem for p in (REPO / "conf" / "experiment").glob("*.yaml"))
RUN_FILES = ("trajectory.txt", "trajectory_kitti.txt", "keyframes.txt", "metrics.json", "trajectory.png",
             "frames.jsonl", ".hydra/config.yaml")
METRIC_KEYS = ("ate_rmse_m", "ate_alignment", "ate_frames", "rpe_trans_m", "rpe_rot_deg", "kitti_t_err_pct",
               "kitti_r_err_deg_per_100m", "psnr", "ssim", "lpips", "n_frames", "n_keyframes", "skipped_frames",
               "wall_s", "fps", "peak_rss_mb", "components")


@pytest.mark.slow
def test_no_argument_run_writes_every_output(tmp_path):
    start = time.perf_counter()
    proc = run_cli("giga", cwd=tmp_path, timeout=1800)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, proc.stderr[-3000:]
    run_dirs = list((tmp_path / "outputs").glob("*/*"))
    assert len(run_dirs) == 1, "the run folder goes under Hydra's run dir, relative to where giga was started"
    run_dir = run_dirs[0]
    for name in RUN_FILES:
        assert (run_dir / name).is_file(), f"{name} missing from the run folder"
    metrics = read_metrics(run_dir)
    for key in METRIC_KEYS:
        assert key in metrics, f"metrics.json lacks {key}"
    assert metrics["status"] == "completed" and metrics["n_frames"] > 100
    assert set(metrics["components"]) == {"depth", "tracker", "map", "renderer", "loop", "backend"}
    # the whole system: the map is fitted and saved, the lap's revisit is closed (measured: 23.9 dB, 1 loop)
    assert all(metrics["components"][g] for g in ("tracker", "map", "renderer", "loop", "backend"))
    assert metrics["psnr"] > 20 and (run_dir / "map.ply").is_file()
    assert metrics["n_loops"] >= 1 and list((run_dir / "loops").glob("*.png"))
    if "renderer" in metrics["fallbacks"]:  # no CUDA here: gsplat falls back to the CPU rasteriser, and says so
        assert metrics["fallbacks"]["renderer"]["used"] == "cpu"
        assert metrics["fallbacks"]["map"]["used"] == "hash_lod_cpu"  # and the paper's map to its CPU budget
    assert "giga completed" in proc.stdout and str(run_dir.name) in proc.stdout
    if elapsed >= 300 and not amx_cpu():  # issue 11: DISK runs in float32 and mapping is slower without AMX
        pytest.xfail(f"giga with no arguments took {elapsed:.0f} s: the 5-minute budget holds on AMX CPUs only")
    assert elapsed < 300, f"giga with no arguments took {elapsed:.0f} s (budget 5 minutes)"


def amx_cpu() -> bool:
    import torch

    return bool(getattr(torch.cpu, "_is_amx_tile_supported", lambda: False)())


def test_gt_tracker_on_synthetic_is_exact(tmp_path):
    proc = run_cli("giga", *SMALL, *ORACLE, *NO_MAP, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = read_metrics(tmp_path / "run")
    assert metrics["ate_rmse_m"] < 1e-6 and metrics["ate_alignment"] == "sim3"
    assert metrics["psnr"] is None and "map" in metrics["image_metrics_note"]


@pytest.mark.skipif(__import__("torch").cuda.is_available(), reason="the fallback is for machines without CUDA")
def test_a_fallback_keeps_the_overrides_it_has(tmp_path):
    """map=hash_lod falls back to its CPU budget, keeping map.iterations=1; renderer.device does not apply to
    renderer=cpu and is dropped, not an error."""
    args = [*SMALL, "data.n_frames=8", *ORACLE, "loop=none", "map.iterations=1", "map.refine_iterations=2",
            "renderer.device=cuda", "eval.lpips=false", f"hydra.run.dir={tmp_path}/run"]
    proc = run_cli("giga", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = read_metrics(tmp_path / "run")
    assert metrics["fallbacks"]["map"]["used"] == "hash_lod_cpu" and "map.cpu_fallback=null" in proc.stdout
    assert metrics["map"]["iterations"] == 1 and metrics["map"]["refine_iterations"] == 2  # the refinement ran too
    assert metrics["fallbacks"]["renderer"]["used"] == "cpu"


@pytest.mark.parametrize(("args", "sentence"), [
    (["tracker=dfv"], "tracker=dfv: tracker has no option dfv (did you mean dfvo?); its options are dfvo, gt, "),
    (["tracker/features=sfit"], "tracker/features has no option sfit (did you mean sift?)"),
    (["tracker.min_matchs=3"], "tracker.min_matchs: tracker has no setting min_matchs (did you mean "
                               "tracker.min_matches?)"),
    (["eval.lpisp=false"], "(did you mean eval.lpips?)"),
    (["trackr=gt"], "giga's config has no setting trackr (did you mean tracker?)"),
    (["tracker.window.sise=3"], "tracker.window.sise: tracker.window has no setting sise (did you mean "
                                "tracker.window.size?)"),
])
def test_a_misspelt_option_or_setting_is_one_line_with_the_closest_names(tmp_path, args, sentence):
    proc = run_cli("giga", *args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr[-2000:]
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("giga: error: ") and sentence in line, line
    assert not (tmp_path / "outputs").exists()  # nothing started, no folder made


def test_a_sweep_an_experiment_runs_as_a_multirun_is_left_to_hydra():
    from giga.cli.overrides import override_problem

    assert override_problem(["+experiment=ablation_decoder", "map_additions=none,all"]) is None
    assert override_problem(["+experiment=ablation_lod", "map.lod.levels=3,1"]) is None
    assert "did you mean map.lod.levels" in override_problem(["map.lod.levls=3"])


@pytest.mark.parametrize(
    "args, needle",
    [
        (["data=kitti"], "data.root"),
        (["data=kitti", "data.root=/nonexistent/kitti"], "/nonexistent/kitti"),
        (["data.stride=0"], "data.stride"),
        (["tracker=gt", "tracker.min_rotation_deg=-1"], "keyframe gate"),
        (["tracker.no_such_key=1"], "no_such_key"),
        (["data=kitti", "data.root=/tmp", "depth=gt"], "sequences"),
        (["eval.max_lost_fraction=2"], "eval.max_lost_fraction"),
        (["pipeline.map_asynchronous=sometimes"], "pipeline.map_asynchronous must be auto, true or false"),
        (["pipeline.map_max_behind=0"], "pipeline.map_max_behind must be an integer >= 1"),
        (["mapping.window_recent=3"], "mapping.window_recent is now pipeline.window_recent"),
        (["eval.alignment=sim4"], "eval.alignment must be one of sim3, se3, none, got 'sim4'"),
        (["map.iterations=abc"], "map.iterations must be an integer, got 'abc'"),
        (["tracker/features=sift", "tracker.features.max_keypoints=many"], "tracker.features.max_keypoints must be"),
        (["loop.asynchronous=sometimes"], "loop.asynchronous must be true or false, got 'sometimes'"),
        (["pipeline.heldout_every=often"], "pipeline.heldout_every must be an integer, got 'often'"),
    ],
)
def test_config_errors_are_one_clear_line(tmp_path, args, needle):
    proc = run_cli("giga", *args, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode != 0
    assert needle in proc.stderr, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr


def test_ground_truth_requirements_are_checked_before_frame_zero(tmp_path, kitti_root):
    proc = run_cli("giga", "data=kitti", f"data.root={kitti_root}", "data.sequence=06", "depth=gt",
                   f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == 2
    assert "depth=gt needs gt depth" in proc.stderr
    assert not (tmp_path / "run" / "frames.jsonl").exists()


@pytest.mark.parametrize(("extra", "code", "status"),
                         [([], 3, "degraded"), (["eval.max_lost_fraction=1"], 0, "completed")])
def test_most_frames_lost_exits_degraded(tmp_path, extra, code, status):
    """Black frames: nothing to track, every frame lost. The run writes everything and exits 3."""
    folder = tmp_path / "black"
    folder.mkdir()
    for i in range(6):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.zeros((96, 320), np.uint8))
    (folder / "intrinsics.yaml").write_text("fx: 200\nfy: 200\ncx: 160\ncy: 48\n")
    proc = run_cli("giga", "data=folder", f"data.root={folder}", "tracker=dfvo", "tracker/features=orb", "depth=none",
                   *NO_MAP, *extra, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == code, proc.stderr[-3000:]
    metrics = read_metrics(tmp_path / "run")
    assert metrics["status"] == status and metrics["n_frames"] == 6 and metrics["n_lost"] >= 5
    assert f"giga {status} (exit {code})" in proc.stdout
    assert (tmp_path / "run" / "trajectory.txt").is_file() and (tmp_path / "run" / "frames.jsonl").is_file()


@pytest.mark.parametrize("name", EXPERIMENTS)
def test_every_experiment_composes(tmp_path, name):
    proc = run_cli("giga", "--cfg", "job", f"+experiment={name}", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "tracker:" in proc.stdout


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["basic", "joblib"])
def test_sweeps(tmp_path, launcher):
    proc = run_cli("giga", "-m", *SMALL, *ORACLE, *NO_MAP, "tracker.min_translation_m=1.0,3.0",
                   f"hydra/launcher={launcher}",
                   f"hydra.sweep.dir={tmp_path}/sweep", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    kfs = [read_metrics(tmp_path / "sweep" / str(i))["n_keyframes"] for i in range(2)]
    assert kfs[0] > kfs[1], "a larger translation gate must give fewer keyframes"


@pytest.mark.slow
def test_kitti_ground_truth_run_on_real_frames(tmp_path, kitti_root):
    proc = run_cli("giga", "data=kitti", f"data.root={kitti_root}", "data.sequence=06", "tracker=gt", "depth=none",
                   "map=none", "loop=none", "backend=none", f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-3000:]
    metrics = read_metrics(tmp_path / "run")
    assert metrics["n_frames"] == 51
    assert metrics["ate_rmse_m"] < 1e-6
    assert metrics["kitti_t_err_pct"] is None, "51 frames of KITTI 06 are shorter than 100 m"


@pytest.mark.slow
def test_wandb_logger_is_offline_by_default(tmp_path):
    env = {"WANDB_MODE": None, "WANDB_API_KEY": None, "WANDB_SILENT": "true"}
    proc = run_cli("giga", "logger=wandb", *SMALL, *ORACLE, *NO_MAP, f"hydra.run.dir={tmp_path}/run", cwd=tmp_path,
                   env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    offline = list((tmp_path / "run" / "wandb").glob("offline-run-*"))
    assert len(offline) == 1, "wandb must write an offline run inside the run folder"
    assert any(offline[0].rglob("*.wandb"))
    assert list(offline[0].glob("files/media/images/trajectory_*.png"))  # the run's picture, logged at its end


@pytest.mark.slow
def test_the_jobs_of_a_sweep_are_one_wandb_group(tmp_path):
    env = {"WANDB_MODE": None, "WANDB_API_KEY": None, "WANDB_SILENT": "true"}
    proc = run_cli("giga", "-m", "logger=wandb", *SMALL, *ORACLE, *NO_MAP, "data.n_frames=8", "seed=0,1",
                   f"hydra.sweep.dir={tmp_path}/sweep-7", cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    for job in ("0", "1"):
        (log,) = (tmp_path / "sweep-7" / job / "wandb").glob("offline-run-*/run-*.wandb")
        assert b"\x07sweep-7" in log.read_bytes()  # a field that is exactly the group (protobuf: length, then bytes)


def test_help_says_what_giga_is_how_to_choose_components_and_gives_examples(tmp_path):
    proc = run_cli("giga", "--help", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("giga: large-scale monocular SLAM")
    assert "tracker: dfvo, gt, " in proc.stdout and "== Examples ==" in proc.stdout
    assert "tracker/features: aliked_lightglue, " in proc.stdout
    assert "schema/" not in proc.stdout  # what the options start from, not options to choose
    assert "_target_" not in proc.stdout  # not the config dump: giga --cfg job shows that
