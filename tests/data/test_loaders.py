"""Every loader on a tiny fake dataset of its layout: selection, intrinsics, GT, timestamps, bad input."""

from __future__ import annotations

import inspect
import json
import logging
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from giga.data.a2d2 import A2D2
from giga.data.euroc import EurocMav
from giga.data.folder import ImageFolder
from giga.data.fourseasons import FourSeasons
from giga.data.kitti import KittiOdometry
from giga.data.kitti360 import Kitti360
from giga.data.tum import TumRgbd
from giga.data.video import VideoFile
from giga.errors import DatasetError

REPO = Path(__file__).resolve().parents[2]
W, H = 32, 24
FX, FY, CX, CY = 30.0, 31.0, 16.0, 12.0
K = np.array([[FX, 0.0, CX], [0.0, FY, CY], [0.0, 0.0, 1.0]])


def write_images(folder: Path, names, size=(W, H)) -> list[Path]:
    """PNGs of ``size`` whose grey level encodes their position (10, 20, 30, ...)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, name in enumerate(names):
        path = folder / name
        cv2.imwrite(str(path), np.full((size[1], size[0]), 10 * (i + 1), np.uint8))
        paths.append(path)
    return paths


def projection(t_x: float = 0.0) -> str:
    """A KITTI-style projection row: K [I | (t_x, 0, 0)]."""
    P = K @ np.hstack([np.eye(3), [[t_x], [0.0], [0.0]]])
    return " ".join(f"{v:.12e}" for v in P.ravel())


def translations(n: int) -> np.ndarray:
    return np.stack([np.arange(n, dtype=float), np.zeros(n), 2.0 * np.arange(n)], axis=1)


def pose_rows_3x4(n: int) -> str:
    poses = np.tile(np.eye(4)[:3], (n, 1, 1))
    poses[:, :, 3] = translations(n)
    return "\n".join(" ".join(f"{v:.6e}" for v in p.ravel()) for p in poses) + "\n"


def corrupt(path: Path) -> None:
    path.write_bytes(b"this is not a png at all")


# --------------------------------------------------------------------------------------------- KITTI


@pytest.fixture
def kitti(tmp_path: Path) -> Path:
    seq = tmp_path / "sequences" / "00"
    write_images(seq / "image_0", [f"{i:06d}.png" for i in range(6)])
    write_images(seq / "image_2", [f"{i:06d}.png" for i in range(6)])
    (seq / "calib.txt").write_text(f"P0: {projection()}\nP1: {projection(-0.5)}\nP2: {projection(0.06)}\n")
    (tmp_path / "poses").mkdir()
    (tmp_path / "poses" / "00.txt").write_text(pose_rows_3x4(6))
    return tmp_path


def test_kitti_frames_intrinsics_gt_and_10hz_times(kitti):
    ds = KittiOdometry(kitti, sequence=0, camera=0)
    assert len(ds) == 6 and ds.name == "kitti"
    assert (ds.intrinsics.fx, ds.intrinsics.fy, ds.intrinsics.cx, ds.intrinsics.cy) == pytest.approx((FX, FY, CX, CY))
    assert (ds.intrinsics.width, ds.intrinsics.height) == (W, H)
    assert ds.gt_poses.shape == (6, 4, 4) and ds.gt_poses.dtype == np.float64
    np.testing.assert_allclose(ds.gt_poses[:, :3, 3], translations(6))
    np.testing.assert_allclose(ds.timestamps, np.arange(6) / 10.0)
    frames = list(ds)
    assert [f.index for f in frames] == list(range(6))
    assert frames[0].image.shape == (H, W, 3) and frames[0].image.dtype == np.uint8
    np.testing.assert_allclose(frames[3].gt_pose, ds.gt_poses[3])


def test_kitti_selection_and_times_file(kitti):
    (kitti / "sequences" / "00" / "times.txt").write_text("\n".join(f"{0.1 * i + 5:.6e}" for i in range(6)))
    ds = KittiOdometry(kitti, sequence="00", camera=0, start=1, end=5, stride=2)
    assert len(ds) == 2
    np.testing.assert_allclose(ds.timestamps, [5.1, 5.3])
    np.testing.assert_allclose(ds.gt_poses[:, :3, 3], translations(6)[[1, 3]])
    frames = list(ds)
    assert [f.source.endswith(n) for f, n in zip(frames, ["000001.png", "000003.png"], strict=True)] == [True, True]
    assert frames[1].image[0, 0, 0] == 40


def test_kitti_camera2_poses_move_onto_the_colour_camera(kitti):
    ds = KittiOdometry(kitti, sequence="00", camera=2)
    # P2 = K [I | (0.06, 0, 0)]: camera 2 sits 6 cm left of camera 0, with the same orientation.
    np.testing.assert_allclose(ds.gt_poses[:, :3, 3], translations(6) + [-0.06, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(ds.gt_poses[:, :3, :3], np.tile(np.eye(3), (6, 1, 1)))


def test_kitti_auto_camera_is_the_colour_one_where_it_exists_and_says_when_it_is_not(kitti, caplog):
    assert KittiOdometry(kitti).camera == 2
    shutil.rmtree(kitti / "sequences" / "00" / "image_2")
    with caplog.at_level(logging.WARNING, logger="giga"):
        assert KittiOdometry(kitti).camera == 0
    assert "no colour camera" in caplog.text and "data.camera=0" in caplog.text


@pytest.mark.parametrize("kept, why", [(0, "an empty colour folder"), (4, "4 colour images against 6 grey ones")])
def test_kitti_auto_camera_passes_over_an_empty_or_partly_unpacked_colour_folder(kitti, caplog, kept, why):
    colour = kitti / "sequences" / "00" / "image_2"
    for image in sorted(colour.iterdir())[kept:]:
        image.unlink()
    with caplog.at_level(logging.WARNING, logger="giga"):
        ds = KittiOdometry(kitti)
    assert ds.camera == 0 and len(ds) == 6
    assert why in caplog.text and "data.camera=0" in caplog.text


def test_kitti_corrupt_image_is_skipped(kitti):
    corrupt(kitti / "sequences" / "00" / "image_0" / "000002.png")
    ds = KittiOdometry(kitti, camera=0)
    frames = list(ds)
    assert [f.index for f in frames] == [0, 1, 3, 4, 5]
    assert len(ds.skipped_frames) == 1 and ds.skipped_frames[0].endswith("000002.png")


@pytest.mark.parametrize(
    ("calib", "match"),
    [
        (f"P0: {projection()}\n", "P2"),  # camera 2 without a P2 row
        (f"P0: {projection()}\nP2: 1 2 3\n", "calib.txt.*3 values"),
        (f"P0: {projection()}\nP2: {projection().replace('e+01', 'x', 1)}\n", "calib.txt.*non-numbers"),
        ("this line has no colon\n", "calib.txt line 1"),
    ],
)
def test_kitti_bad_calibration(kitti, calib, match):
    (kitti / "sequences" / "00" / "calib.txt").write_text(calib)
    with pytest.raises(DatasetError, match=match):
        KittiOdometry(kitti, camera=2)


def test_kitti_bad_inputs(kitti, tmp_path):
    with pytest.raises(DatasetError, match="data.root"):
        KittiOdometry(tmp_path / "nowhere")
    with pytest.raises(DatasetError, match="data.root"):
        KittiOdometry(None)
    with pytest.raises(DatasetError, match="sequences/07"):
        KittiOdometry(kitti, sequence="07")
    with pytest.raises(DatasetError, match="sequence"):
        KittiOdometry(kitti, sequence="abc")
    (kitti / "poses" / "00.txt").write_text(pose_rows_3x4(5))
    with pytest.raises(DatasetError, match="00.txt has 5 entries"):
        KittiOdometry(kitti)
    (kitti / "poses" / "00.txt").write_text("1 2 3\n")
    with pytest.raises(DatasetError, match="00.txt line 1"):
        KittiOdometry(kitti)
    (kitti / "poses" / "00.txt").unlink()
    write_images(kitti / "sequences" / "00" / "image_0", ["000003.png"], size=(40, 24))
    with pytest.raises(DatasetError, match="000003.png is 40x24"):
        KittiOdometry(kitti, camera=0)
    (kitti / "sequences" / "00" / "calib.txt").unlink()
    with pytest.raises(DatasetError, match="calib.txt"):
        KittiOdometry(kitti)


def kitti_row(R, t=(1.0, 0.0, 2.0)) -> str:
    """One line of a KITTI poses file, printed with 6 digits as the official files are."""
    return " ".join(f"{v:.6e}" for v in np.hstack([np.asarray(R, float), np.reshape(t, (3, 1))]).ravel())


SHEARED = np.array([[1.0, 0.4, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


@pytest.mark.parametrize(
    ("rotation", "match"),
    [
        (SHEARED, r"00.txt line 3: the rotation is not orthonormal \(\|R\^T R - I\| = 0.4\); fix or remove that line$"),
        (np.diag([1.0, 1.0, -1.0]), r"00.txt line 3: the rotation has determinant -1, not 1 \(a reflection\); fix or"),
        (np.full((3, 3), np.nan), r"00.txt line 3: the pose holds non-finite values; fix or remove that line$"),
    ],
    ids=["not_orthonormal", "reflection", "nan"],
)
def test_kitti_bad_ground_truth_pose_names_its_line(kitti, rotation, match):
    lines = pose_rows_3x4(6).splitlines()
    lines[2] = kitti_row(rotation)
    (kitti / "poses" / "00.txt").write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=match) as info:
        KittiOdometry(kitti)
    assert "\n" not in str(info.value) and str(info.value).count(";") == 1  # one sentence


def test_kitti_ground_truth_printed_with_six_digits_is_accepted(kitti):
    R = Rotation.from_euler("xyz", [3.0, -41.0, 7.5], degrees=True).as_matrix()
    (kitti / "poses" / "00.txt").write_text("".join(kitti_row(R, (i, 0, 2 * i)) + "\n" for i in range(6)))
    np.testing.assert_allclose(KittiOdometry(kitti).gt_poses[:, :3, :3], np.tile(R, (6, 1, 1)), atol=1e-6)


def test_empty_image_folder_and_bad_selection(kitti):
    for p in (kitti / "sequences" / "00" / "image_2").iterdir():
        p.unlink()
    with pytest.raises(DatasetError, match="image_2 holds no images"):
        KittiOdometry(kitti, camera=2)
    with pytest.raises(DatasetError, match="data.start"):
        KittiOdometry(kitti, camera=0, start=6)
    with pytest.raises(DatasetError, match="data.stride"):
        KittiOdometry(kitti, camera=0, stride=0)


# ----------------------------------------------------------------------------------------- KITTI-360

DRIVE = "2013_05_28_drive_0003_sync"


@pytest.fixture
def kitti360(tmp_path: Path) -> Path:
    cam = tmp_path / "data_2d_raw" / DRIVE / "image_00"
    write_images(cam / "data_rect", [f"{i:010d}.png" for i in range(6)])
    (cam / "timestamps.txt").write_text("".join(f"2013-05-28 08:46:0{i}.500000000\n" for i in range(6)))
    (tmp_path / "calibration").mkdir()
    (tmp_path / "calibration" / "perspective.txt").write_text(
        f"calib_time: 09-Jan-2012 14:00:15\nS_rect_00: {W} {H}\nP_rect_00: {projection()}\n"
        f"P_rect_01: {projection(-0.6)}\n"
    )
    poses = tmp_path / "data_poses" / DRIVE
    poses.mkdir(parents=True)
    rows = []
    for frame in (1, 2, 4):  # frames 0, 3 and 5 have no pose
        T = np.eye(4)
        T[:3, 3] = [frame, 0.0, 0.0]
        rows.append(f"{frame} " + " ".join(f"{v:.6f}" for v in T.ravel()))
    (poses / "cam0_to_world.txt").write_text("\n".join(rows) + "\n")
    return tmp_path


def test_kitti360_keeps_frames_with_poses(kitti360, caplog):
    with caplog.at_level(logging.INFO, logger="giga.data.kitti360"):
        ds = Kitti360(kitti360, sequence=3)
    assert "3 of 6 frames have a pose" in caplog.text
    assert len(ds) == 3 and ds.intrinsics.fx == pytest.approx(FX)
    np.testing.assert_allclose(ds.gt_poses[:, 0, 3], [1.0, 2.0, 4.0])
    t0 = 1369730760.5  # 2013-05-28 08:46:00.5 UTC
    np.testing.assert_allclose(ds.timestamps, t0 + np.array([1.0, 2.0, 4.0]))
    assert [Path(f.source).name for f in ds] == ["0000000001.png", "0000000002.png", "0000000004.png"]


def test_kitti360_without_poses_or_times(kitti360):
    (kitti360 / "data_poses" / DRIVE / "cam0_to_world.txt").unlink()
    (kitti360 / "data_2d_raw" / DRIVE / "image_00" / "timestamps.txt").unlink()
    ds = Kitti360(kitti360, sequence=DRIVE, start=2)
    assert len(ds) == 4 and ds.gt_poses is None
    np.testing.assert_allclose(ds.timestamps, [0.2, 0.3, 0.4, 0.5])


def test_kitti360_right_camera_poses(kitti360):
    write_images(kitti360 / "data_2d_raw" / DRIVE / "image_01" / "data_rect", [f"{i:010d}.png" for i in range(6)])
    ds = Kitti360(kitti360, sequence=DRIVE, camera=1)
    # P_rect_01 = K [I | (-0.6, 0, 0)]: camera 1 sits 0.6 m right of camera 0.
    np.testing.assert_allclose(ds.gt_poses[:, 0, 3], [1.6, 2.6, 4.6], atol=1e-9)
    np.testing.assert_allclose(ds.timestamps, [0.1, 0.2, 0.4])  # no image_01/timestamps.txt: 10 Hz


def test_kitti360_bad_inputs(kitti360):
    with pytest.raises(DatasetError, match="drive_0000_sync"):
        Kitti360(kitti360)
    (kitti360 / "calibration" / "perspective.txt").write_text(f"P_rect_00: {projection()}\n")
    with pytest.raises(DatasetError, match="perspective.txt has no P_rect_01"):
        Kitti360(kitti360, sequence=3, camera=1)
    stamps = kitti360 / "data_2d_raw" / DRIVE / "image_00" / "timestamps.txt"
    stamps.write_text("2013-05-28 08:46:00.5\n")
    with pytest.raises(DatasetError, match="timestamps.txt has 1 entries"):
        Kitti360(kitti360, sequence=3)
    stamps.write_text("yesterday noon\n" * 6)
    with pytest.raises(DatasetError, match="timestamps.txt"):
        Kitti360(kitti360, sequence=3)


def test_kitti360_bad_ground_truth_pose_names_its_line(kitti360):
    path = kitti360 / "data_poses" / DRIVE / "cam0_to_world.txt"
    lines = path.read_text().splitlines()
    lines[1] = lines[1].rsplit(" ", 1)[0] + " 2.000000"  # the last row [0, 0, 0, 2]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match=r"cam0_to_world.txt line 2: the last row is \[0.0, 0.0, 0.0, 2.0\]"):
        Kitti360(kitti360, sequence=3)


# ---------------------------------------------------------------------------------------------- TUM


@pytest.fixture
def tum(tmp_path: Path) -> Path:
    folder = tmp_path / "rgbd_dataset_freiburg1_xyz"
    times = 100.0 + np.arange(5) / 30.0
    write_images(folder / "rgb", [f"{t:.6f}.png" for t in times])
    (folder / "depth").mkdir()
    for t in times[:4]:  # the last frame has no depth
        cv2.imwrite(str(folder / "depth" / f"{t + 0.005:.6f}.png"), np.full((H, W), 5000, np.uint16))
    (folder / "rgb.txt").write_text("# color images\n# file\n" + "".join(f"{t:.6f} rgb/{t:.6f}.png\n" for t in times))
    (folder / "depth.txt").write_text("".join(f"{t + 0.005:.6f} depth/{t + 0.005:.6f}.png\n" for t in times[:4]))
    quat = Rotation.from_euler("z", 90, degrees=True).as_quat()  # x y z w
    gt = [f"{t + 0.001:.4f} {i} 0 0 " + " ".join(map(str, quat)) for i, t in enumerate(times) if i != 2]
    (folder / "groundtruth.txt").write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(gt) + "\n")
    return folder


def test_tum_associates_depth_and_gt(tum):
    ds = TumRgbd(tum.parent, sequence=tum.name)
    assert len(ds) == 4  # frame 2 has no pose within max_dt
    assert (ds.intrinsics.fx, ds.intrinsics.fy, ds.intrinsics.cx, ds.intrinsics.cy) == (517.3, 516.5, 318.6, 255.3)
    np.testing.assert_allclose(ds.timestamps, 100.0 + np.array([0, 1, 3, 4]) / 30.0)
    np.testing.assert_allclose(ds.gt_poses[:, 0, 3], [0, 1, 3, 4])
    np.testing.assert_allclose(ds.gt_poses[0, :3, :3], Rotation.from_euler("z", 90, degrees=True).as_matrix())
    frames = list(ds)
    assert frames[0].gt_depth.dtype == np.float32
    np.testing.assert_allclose(frames[0].gt_depth, 1.0)
    assert frames[-1].gt_depth is None


def test_tum_without_gt_keeps_all_frames_and_overrides_intrinsics(tum):
    (tum / "groundtruth.txt").unlink()
    (tum / "depth.txt").unlink()
    ds = TumRgbd(tum, fx=500.0, cy=240.0, stride=2)
    assert len(ds) == 3 and ds.gt_poses is None and not ds.has_gt_depth
    assert (ds.intrinsics.fx, ds.intrinsics.fy, ds.intrinsics.cy) == (500.0, 516.5, 240.0)


def test_tum_bad_inputs(tum, tmp_path):
    with pytest.raises(DatasetError, match="sequence folder"):
        TumRgbd(tum.parent, sequence="rgbd_dataset_freiburg9")
    renamed = tum.rename(tmp_path / "my_room")
    with pytest.raises(DatasetError, match="freiburg1/2/3.*data.fx"):
        TumRgbd(renamed)
    assert len(TumRgbd(renamed, fx=1, fy=1, cx=1, cy=1)) == 4
    (renamed / "groundtruth.txt").write_text("1 2 3\n")
    with pytest.raises(DatasetError, match="groundtruth.txt line 1"):
        TumRgbd(renamed, fx=1, fy=1, cx=1, cy=1)
    (renamed / "groundtruth.txt").write_text("5.0 0 0 0 0 0 0 1\n")
    with pytest.raises(DatasetError, match="groundtruth.txt"):
        TumRgbd(renamed, fx=1, fy=1, cx=1, cy=1)
    (renamed / "rgb.txt").write_text("# nothing\n")
    with pytest.raises(DatasetError, match="rgb.txt lists no frames"):
        TumRgbd(renamed, fx=1, fy=1, cx=1, cy=1)
    (renamed / "rgb.txt").unlink()
    with pytest.raises(DatasetError, match="rgb.txt"):
        TumRgbd(renamed, fx=1, fy=1, cx=1, cy=1)


def test_tum_bad_ground_truth_pose_names_its_line(tum):
    path = tum / "groundtruth.txt"
    lines = path.read_text().splitlines()  # a header comment, then one pose a line
    fields = lines[3].split()
    lines[3] = " ".join([fields[0], "nan", *fields[2:]])
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match="groundtruth.txt line 4: the pose holds non-finite values; fix or remove"):
        TumRgbd(tum)


# -------------------------------------------------------------------------------------------- EuRoC

T_BS = np.array([[0, -1, 0, 0.1], [1, 0, 0, 0.0], [0, 0, 1, 0.0], [0, 0, 0, 1.0]])
DIST = [-0.05, 0.01, 0.0, 0.0]


@pytest.fixture
def euroc(tmp_path: Path) -> Path:
    cam = tmp_path / "MH_01_easy" / "mav0" / "cam0"
    stamps = [1_403_636_579_000_000_000 + i * 50_000_000 for i in range(6)]
    write_images(cam / "data", [f"{s}.png" for s in stamps])
    (cam / "data.csv").write_text("#timestamp [ns],filename\n" + "".join(f"{s},{s}.png\n" for s in stamps))
    sensor = {
        "sensor_type": "camera",
        "T_BS": {"cols": 4, "rows": 4, "data": T_BS.ravel().tolist()},
        "rate_hz": 20,
        "resolution": [W, H],
        "camera_model": "pinhole",
        "intrinsics": [FX, FY, CX, CY],
        "distortion_model": "radial-tangential",
        "distortion_coefficients": DIST,
    }
    (cam / "sensor.yaml").write_text("# General sensor definitions.\n" + yaml.safe_dump(sensor))
    gt_dir = tmp_path / "MH_01_easy" / "mav0" / "state_groundtruth_estimate0"
    gt_dir.mkdir()
    # GT from frame 1 to frame 4 at 40 Hz, moving 1 m/s along x, rotating about z.
    lines = ["#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], ..."]
    for k in range(7):
        t = stamps[1] + k * 25_000_000
        x, yaw = (t - stamps[0]) * 1e-9, k * 0.1
        qw, qz = np.cos(yaw / 2), np.sin(yaw / 2)
        lines.append(f"{t},{x},0,0,{qw},0,0,{qz}," + ",".join(["0"] * 9))
    (gt_dir / "data.csv").write_text("\n".join(lines) + "\n")
    return tmp_path


def test_euroc_interpolates_gt_and_undistorts(euroc):
    ds = EurocMav(euroc, sequence="MH_01_easy")
    assert len(ds) == 4  # frames 0 and 5 lie outside the GT span
    new_K, _ = cv2.getOptimalNewCameraMatrix(K, np.array(DIST), (W, H), alpha=0)
    np.testing.assert_allclose(ds.intrinsics.K, new_K)
    np.testing.assert_allclose(ds.timestamps, 1_403_636_579 + 0.05 * np.arange(1, 5))
    # frame 2 lies between GT samples 1 and 2: yaw 0.15, body at x = 0.1 s * 1 m/s.
    world_T_body = np.eye(4)
    world_T_body[:3, :3] = Rotation.from_euler("z", 0.2).as_matrix()
    world_T_body[:3, 3] = [0.1, 0.0, 0.0]
    np.testing.assert_allclose(ds.gt_poses[1], world_T_body @ T_BS, atol=1e-6)
    frame = ds.frame(0)
    assert frame.image.shape == (H, W, 3) and frame.intrinsics == ds.intrinsics


def test_euroc_bad_inputs(euroc):
    seq = euroc / "MH_01_easy"
    sensor = seq / "mav0" / "cam0" / "sensor.yaml"
    sensor.write_text(sensor.read_text().replace(f"- {W}\n", "- 640\n"))
    with pytest.raises(DatasetError, match="sensor.yaml is for 640x24 images but the images are 32x24"):
        EurocMav(seq)
    sensor.write_text("intrinsics: [1, 2]\n")
    with pytest.raises(DatasetError, match="sensor.yaml is malformed"):
        EurocMav(seq)
    sensor.unlink()
    with pytest.raises(DatasetError, match="sensor.yaml does not exist"):
        EurocMav(seq)
    (seq / "mav0" / "cam0" / "data.csv").write_text("1403636579000000000\n")
    with pytest.raises(DatasetError, match="data.csv line 1"):
        EurocMav(seq)


def test_euroc_bad_ground_truth_quaternion_names_its_line(euroc):
    path = euroc / "MH_01_easy" / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    lines = path.read_text().splitlines()
    fields = lines[2].split(",")
    lines[2] = ",".join([*fields[:4], "0", "0", "0", "0", *fields[8:]])  # q = 0
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match="data.csv line 3: the quaternion is zero or non-finite; fix or remove"):
        EurocMav(euroc / "MH_01_easy")


# ----------------------------------------------------------------------------------------- 4Seasons


@pytest.fixture
def fourseasons(tmp_path: Path) -> Path:
    rec = tmp_path / "recording_2020-03-24_17-36-22"
    stamps = [1_585_067_803_000_000_000 + i * 100_000_000 for i in range(5)]
    write_images(rec / "undistorted_images" / "cam0", [f"{s}.png" for s in stamps])
    (rec / "times.txt").write_text("".join(f"{s} {s * 1e-9:.6f} 3.2\n" for s in stamps))
    lines = ["# frame_id, tx, ty, tz, qx, qy, qz, qw, scale, fusion_quality, v3"]
    lines += [f"{s}, {2.0 * i}, 0, 0, 0, 0, 0, 1, 1.0, 1, 0" for i, s in enumerate(stamps[:4]) if i != 1]
    (rec / "GNSSPoses.txt").write_text("\n".join(lines) + "\n")
    (tmp_path / "calibration").mkdir()
    (tmp_path / "calibration" / "undistorted_calib_0.txt").write_text(
        f"Pinhole {FX} {FY} {CX} {CY} 0\n{W} {H}\ncrop\n{W} {H}\n"
    )
    return tmp_path


def test_fourseasons_interpolates_keyframe_poses(fourseasons):
    ds = FourSeasons(fourseasons, sequence="recording_2020-03-24_17-36-22")
    assert len(ds) == 4  # the last frame is after the last keyframe
    assert ds.intrinsics.K == pytest.approx(K)
    np.testing.assert_allclose(ds.gt_poses[:, 0, 3], [0.0, 2.0, 4.0, 6.0], atol=1e-5)  # ns in float64
    np.testing.assert_allclose(ds.timestamps - ds.timestamps[0], [0.0, 0.1, 0.2, 0.3], atol=1e-6)


def test_fourseasons_vio_fallback_and_bad_calibration(fourseasons):
    rec = fourseasons / "recording_2020-03-24_17-36-22"
    (rec / "GNSSPoses.txt").unlink()
    stamps = sorted(int(p.stem) for p in (rec / "undistorted_images" / "cam0").iterdir())
    (rec / "result.txt").write_text("".join(f"{s * 1e-9:.9f} 0 {i} 0 0 0 0 1\n" for i, s in enumerate(stamps)))
    ds = FourSeasons(rec)
    assert len(ds) == 5
    np.testing.assert_allclose(ds.gt_poses[:, 1, 3], np.arange(5), atol=1e-5)
    (fourseasons / "calibration" / "undistorted_calib_0.txt").write_text("Pinhole 1 2\n")
    with pytest.raises(DatasetError, match="undistorted_calib_0.txt is malformed"):
        FourSeasons(rec)
    (fourseasons / "calibration" / "undistorted_calib_0.txt").unlink()
    with pytest.raises(DatasetError, match="undistorted_calib_0.txt does not exist"):
        FourSeasons(rec)


def test_fourseasons_bad_ground_truth_pose_names_its_line(fourseasons):
    path = fourseasons / "recording_2020-03-24_17-36-22" / "GNSSPoses.txt"
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace(", 0, 0, 0, 0, 0, 1,", ", inf, 0, 0, 0, 0, 1,", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DatasetError, match="GNSSPoses.txt line 3: the pose holds non-finite values"):
        FourSeasons(fourseasons, sequence="recording_2020-03-24_17-36-22")


# --------------------------------------------------------------------------------------------- A2D2


@pytest.fixture
def a2d2(tmp_path: Path) -> Path:
    cam = tmp_path / "20180810_150607" / "camera" / "cam_front_center"
    paths = write_images(cam, [f"20180810150607_camera_frontcenter_{i:09d}.png" for i in range(4)])
    for i, p in enumerate(paths):
        p.with_suffix(".json").write_text(json.dumps({"cam_tstamp": 1533906367000000 + i * 33333, "cam_name": "x"}))
    config = {"cameras": {"front_center": {
        "CamMatrix": K.tolist(), "CamMatrixOriginal": K.tolist(), "Distortion": [[0.0, 0.0, 0.0, 0.0, 0.0]],
        "Resolution": [W, H], "Lens": "Telecam",
    }}}
    (tmp_path / "cams_lidars.json").write_text(json.dumps(config))
    return tmp_path


def test_a2d2_front_center(a2d2):
    ds = A2D2(a2d2, sequence="20180810_150607", end=3)
    assert len(ds) == 3 and ds.gt_poses is None
    assert ds.intrinsics.K == pytest.approx(K)
    np.testing.assert_allclose(ds.timestamps, 1533906367.0 + 0.033333 * np.arange(3))
    frame = ds.frame(1)
    assert frame.image.shape == (H, W, 3) and int(frame.image[12, 16, 0]) == 20  # zero distortion: unchanged


def test_a2d2_bad_inputs(a2d2):
    cam = a2d2 / "20180810_150607" / "camera" / "cam_front_center"
    (cam / "20180810150607_camera_frontcenter_000000002.json").write_text("{}")
    with pytest.raises(DatasetError, match="000000002.json has no numeric cam_tstamp"):
        A2D2(a2d2, sequence="20180810_150607")
    (cam / "20180810150607_camera_frontcenter_000000002.json").unlink()
    with pytest.raises(DatasetError, match="000000002.json does not exist"):
        A2D2(a2d2, sequence="20180810_150607")
    (cam / "20180810150607_camera_frontcenter_000000002.png").unlink()
    (a2d2 / "cams_lidars.json").write_text(json.dumps({"cameras": {}}))
    with pytest.raises(DatasetError, match="cams_lidars.json is malformed"):
        A2D2(a2d2, sequence="20180810_150607")


# -------------------------------------------------------------------------------- folder and video


def write_intrinsics(path: Path, **extra) -> None:
    path.write_text(yaml.safe_dump({"fx": FX, "fy": FY, "cx": CX, "cy": CY, **extra}))


def test_image_folder(tmp_path):
    write_images(tmp_path, [f"img_{i:03d}.jpg" for i in range(5)])
    write_intrinsics(tmp_path / "intrinsics.yaml", width=W, height=H)
    ds = ImageFolder(tmp_path, fps=5.0, stride=2)
    assert len(ds) == 3 and ds.intrinsics.K == pytest.approx(K) and ds.gt_poses is None
    np.testing.assert_allclose(ds.timestamps, [0.0, 0.4, 0.8])
    corrupt(tmp_path / "img_002.jpg")
    ds = ImageFolder(tmp_path)
    assert len(list(ds)) == 4 and ds.skipped_frames == [str(tmp_path / "img_002.jpg")]


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (None, "intrinsics.yaml does not exist.*fx, fy, cx, cy"),
        ("fx: 1\nfy: 1\ncx: 1\n", "intrinsics.yaml has no key 'cy'.*fx, fy, cx, cy"),
        ("fx: [1\n", "intrinsics.yaml is not valid YAML"),
        ("fx: a\nfy: 1\ncx: 1\ncy: 1\n", "intrinsics.yaml holds a non-number"),
        (f"fx: 1\nfy: 1\ncx: 1\ncy: 1\nwidth: 64\nheight: {H}\n", "intrinsics.yaml is for 64x24 images but .* 32x24"),
        ("fx: -1\nfy: 1\ncx: 1\ncy: 1\n", "intrinsics.yaml is unusable"),
    ],
)
def test_image_folder_bad_intrinsics(tmp_path, content, match):
    write_images(tmp_path, ["a.png", "b.png"])
    if content is not None:
        (tmp_path / "intrinsics.yaml").write_text(content)
    with pytest.raises(DatasetError, match=match):
        ImageFolder(tmp_path)


@pytest.fixture
def video(tmp_path: Path) -> Path:
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 25.0, (W, H))
    for i in range(8):
        writer.write(np.full((H, W, 3), 25 * (i + 1), np.uint8))
    writer.release()
    write_intrinsics(tmp_path / "clip.yaml")
    return path


def test_video_reads_frames_in_order_and_on_demand(video):
    ds = VideoFile(video, stride=3)
    try:
        assert len(ds) == 3 and ds.index.images[5] == f"{video}#5"
        np.testing.assert_allclose(ds.timestamps, [0.0, 0.12, 0.24])
        assert ds.intrinsics.K == pytest.approx(K) and (ds.intrinsics.width, ds.intrinsics.height) == (W, H)
        levels = [float(f.image.mean()) for f in ds]
        np.testing.assert_allclose(levels, [25, 100, 175], atol=3)
        assert ds.frame(0).image.mean() == pytest.approx(25, abs=3)  # seeks back
        assert ds.frame(2).source == f"{video}#6"
    finally:
        ds.close()
    assert ds.frame(1).image.mean() == pytest.approx(100, abs=3)  # reopens after close
    ds.close()


def test_video_bad_inputs(video, tmp_path):
    with pytest.raises(DatasetError, match="fx, fy, cx, cy"):
        VideoFile(video, intrinsics=tmp_path / "missing.yaml")
    with pytest.raises(DatasetError, match="data.fps"):
        VideoFile(video, fps=0)
    with pytest.raises(DatasetError, match="not a video file"):
        VideoFile(tmp_path)
    garbage = tmp_path / "broken.avi"
    garbage.write_bytes(b"\0" * 100)
    with pytest.raises(DatasetError, match="broken.avi"):
        VideoFile(garbage)


# ------------------------------------------------------------------------------------------ configs


@pytest.mark.parametrize("name", ["kitti", "kitti360", "tum", "euroc", "fourseasons", "a2d2", "folder", "video"])
def test_config_keys_are_the_constructor_arguments(name):
    """The composed option (its YAML over the schema of its class) holds exactly the constructor's arguments."""
    from hydra.utils import get_class
    from omegaconf import OmegaConf

    from giga.testing.configs import composed

    config = OmegaConf.to_container(composed(f"data={name}").data, resolve=False)
    params = inspect.signature(get_class(config.pop("_target_")).__init__).parameters
    assert set(config) == set(params) - {"self"}
    assert config["root"] == "???"
    assert {k: config[k] for k in ("start", "end", "stride")} == {"start": 0, "end": None, "stride": 1}
