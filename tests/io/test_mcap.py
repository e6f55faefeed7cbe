import numpy as np
import pytest

pytest.importorskip("mcap_ros2", reason="MCAP tests need the mcap extra: pip install 'hri-bench[mcap]'")

from mcap.reader import make_reader  # noqa: E402
from mcap.well_known import SchemaEncoding  # noqa: E402
from mcap_ros2.writer import Writer  # noqa: E402

from bench.datasets.mcap_skeleton import MCAPSkeleton, write  # noqa: E402
from bench.core.errors import DatasetError, StoreError  # noqa: E402
from bench.report.export import export_run_mcap  # noqa: E402
from bench.io.mcap_io import (SKELETON_MSGDEF, SKELETON_TYPE, read_mcap,  # noqa: E402
                              topic_prefixes, write_episodes_mcap)
from bench.run.store import SCHEMA_VERSION, Store, read_record  # noqa: E402
from bench.geometry.skeletons import COCO17, UNITY18  # noqa: E402
from bench.core.types import CellKey, Episode, Prediction, RunRecord, Stream  # noqa: E402


def _fusion_episode(rng, eid="walk_01@400ms", t=8):
    truth = rng.normal(0, 0.3, (t, 18, 3))
    ts = np.arange(t) / 30.0
    upper = Stream("upper", truth[:, :10] + 0.01, ts, tuple(range(10)), delay=0.0)
    full = Stream("full", truth + 0.02, ts, tuple(range(18)), delay=0.4, noise_std=0.03)
    full.joints[3, 5] = np.nan                                              # a dropped joint
    return Episode(id=eid, dataset="dlsam", subject="s1", fps=30.0, skeleton=UNITY18,
                   labels={"category": "daily", "delay": "400ms"}, joints3d=truth,
                   confidence=rng.uniform(0, 1, (t, 18)), streams=(upper, full))


def _keypoint_episode(rng, t=4, with_frames=False):
    kp = np.concatenate([rng.uniform(0, 640, (t, 2, 17, 2)), rng.integers(0, 3, (t, 2, 17, 1))], axis=-1)
    kp[1, 1] = np.nan                                                       # no second person in frame 1
    tids = np.tile(np.array([3, 7]), (t, 1))
    tids[1, 1] = -1
    images = rng.integers(0, 255, (t, 6, 5, 3), dtype=np.uint8)
    return Episode(id="000000000785.jpg", dataset="coco", subject="", fps=25.0, skeleton=COCO17,
                   joints2d=kp, track_ids=tids, frames=(lambda: images) if with_frames else None), images


def test_round_trip_through_the_adapter(tmp_path):
    rng = np.random.default_rng(0)
    fusion = _fusion_episode(rng)
    kp, images = _keypoint_episode(rng, with_frames=True)
    write([fusion, kp], tmp_path, name="run")
    ds = MCAPSkeleton(tmp_path)
    back = {e.id: e for e in ds.episodes()}
    assert sorted(back) == sorted([fusion.id, kp.id])
    b = back[fusion.id]
    assert b.dataset == "mcap" and b.meta["source_dataset"] == "dlsam" and b.skeleton is UNITY18
    assert b.fps == 30.0 and b.subject == "s1" and b.labels == fusion.labels
    np.testing.assert_array_equal(b.joints3d, fusion.joints3d)                      # float64 points: exact
    np.testing.assert_allclose(b.confidence, fusion.confidence, rtol=1e-7)          # float32 on the wire
    for s in fusion.streams:
        bs = b.stream(s.name)
        np.testing.assert_array_equal(bs.joints, s.joints)                          # NaN kept
        np.testing.assert_allclose(bs.timestamps, s.timestamps, atol=1e-9)
        assert bs.joint_index == s.joint_index and bs.delay == s.delay and bs.noise_std == s.noise_std
    k = back[kp.id]
    assert k.skeleton is COCO17 and k.joints3d is None and k.fps == 25.0
    np.testing.assert_array_equal(k.joints2d, kp.joints2d)
    np.testing.assert_array_equal(k.track_ids, kp.track_ids)
    np.testing.assert_array_equal(np.stack(k.frames()), images)
    assert b.frames is None
    assert len(ds.revision) == 12


def test_predictions_read_back_beside_ground_truth(tmp_path):
    rng = np.random.default_rng(1)
    ep = _fusion_episode(rng)
    pred = Prediction(episode_id=ep.id, joints3d=ep.joints3d + 0.05)
    kp, _ = _keypoint_episode(rng)
    kp_pred = Prediction(episode_id=kp.id, joints2d=kp.joints2d * 1.01, track_ids=kp.track_ids)
    write([ep, kp], tmp_path, predictions=[pred, kp_pred], method="ekf@1")
    ds = MCAPSkeleton(tmp_path)
    preds = {p.episode_id: p for p in ds.predictions("ekf@1")}
    np.testing.assert_array_equal(preds[ep.id].joints3d, pred.joints3d)
    np.testing.assert_array_equal(ds.episodes()[0].joints3d, ep.joints3d)          # truth untouched
    np.testing.assert_allclose(preds[kp.id].joints2d, kp_pred.joints2d, rtol=1e-6)  # score is float32
    with pytest.raises(DatasetError, match=r"no predictions of method 'hold-last@1'.*\['ekf@1'\]"):
        ds.predictions("hold-last@1")
    assert read_mcap(tmp_path / "episodes.mcap").method == "ekf@1"


def test_schema_topics_and_log_times(tmp_path):
    ep = _fusion_episode(np.random.default_rng(2), eid="9 walk/01")
    path = write_episodes_mcap(tmp_path / "a.mcap", [ep], start_time_ns=1_700_000_000_000_000_000)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        schema = schemas[SKELETON_TYPE]
        times = {}
        for _, channel, message in reader.iter_messages():
            times.setdefault(channel.topic, []).append(message.log_time)
    assert header.profile == "ros2"
    assert sorted(schemas) == ["foxglove.SceneUpdate", SKELETON_TYPE]
    assert schema.encoding == SchemaEncoding.ROS2 and schemas["foxglove.SceneUpdate"].encoding == "jsonschema"
    text = schema.data.decode()
    for dep in ("MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: geometry_msgs/Point"):
        assert dep in text
    prefix = topic_prefixes([ep.id])[ep.id]
    assert prefix == "e9_walk_01"
    assert sorted(times) == [f"/{prefix}/ground_truth/joints3d", f"/{prefix}/ground_truth/scene",
                             f"/{prefix}/stream/full/joints3d", f"/{prefix}/stream/upper/joints3d"]
    t0 = 1_700_000_000_000_000_000
    assert times[f"/{prefix}/ground_truth/joints3d"][:2] == [t0, t0 + 33_333_333]
    assert times[f"/{prefix}/stream/full/joints3d"][0] == t0 + 400_000_000              # logged when available
    (back,) = read_mcap(path).episodes
    assert back.id == "9 walk/01"
    np.testing.assert_allclose(back.stream("full").timestamps, ep.stream("full").timestamps, atol=1e-9)


def test_recording_without_metadata_is_inferred(tmp_path):
    """A recording made elsewhere: only the topics and messages, no hri_bench metadata."""
    path = tmp_path / "robot.mcap"
    pts = np.random.default_rng(3).normal(size=(5, 17, 3))
    with open(path, "wb") as fh, Writer(fh) as w:
        schema = w.register_msgdef(SKELETON_TYPE, SKELETON_MSGDEF)
        for k in range(5):
            ns = 10**9 + k * 50_000_000                                               # 20 Hz
            w.write_message("/person/ground_truth/joints3d", schema, {
                "header": {"stamp": {"sec": ns // 10**9, "nanosec": ns % 10**9}, "frame_id": "map"},
                "layout": "coco17", "joint_names": list(COCO17.joints), "track_ids": [],
                "positions": [{"x": x, "y": y, "z": z} for x, y, z in pts[k]], "confidence": []}, log_time=ns)
    (ep,) = MCAPSkeleton(tmp_path).episodes()
    assert ep.id == "person" and ep.skeleton is COCO17 and ep.fps == pytest.approx(20.0)
    np.testing.assert_array_equal(ep.joints3d, pts)


def test_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="expected at least one .mcap recording"):
        MCAPSkeleton(tmp_path / "empty").episodes()
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "x.mcap").write_bytes(b"\x89MCAP0\r\nnot really")
    with pytest.raises(DatasetError, match=r"x\.mcap: expected a readable MCAP recording"):
        MCAPSkeleton(tmp_path / "bad").episodes()
    ep = _fusion_episode(np.random.default_rng(4))
    (tmp_path / "dup").mkdir()
    write([ep], tmp_path / "dup", name="a")
    write([ep], tmp_path / "dup", name="b")
    with pytest.raises(DatasetError, match=r"b\.mcap: episode 'walk_01@400ms' is also in a\.mcap"):
        MCAPSkeleton(tmp_path / "dup").episodes()


def _record(store, stem, preds):
    ref = store.write_predictions(stem, preds)
    key = CellKey(task="fusion", dataset="dlsam", dataset_revision="abc", split="dlsam-1-2", method="ekf",
                  method_version="1", config_hash="x", seed=0, protocol_hash="y", inputs_hash="z")
    rec = RunRecord(schema_version=SCHEMA_VERSION, key=key, metrics=(), latency=None, complexity={},
                    provenance={}, predictions=ref, config={}, synthetic=True, n_episodes=len(preds))
    return store.write_record(stem, rec)


def test_export_run_writes_predictions_beside_truth(tmp_path):
    rng = np.random.default_rng(5)
    eps = [_fusion_episode(rng, eid=f"s{i}@400ms") for i in range(2)]
    preds = [Prediction(episode_id=e.id, joints3d=e.joints3d * 0.9) for e in eps]
    store = Store(tmp_path / "store")
    record_path = _record(store, "fusion__dlsam__dlsam-1-2__ekf__seed0", preds)
    out = export_run_mcap(store, read_record(record_path), tmp_path / "run.mcap", episodes=eps)
    rec = read_mcap(out)
    assert rec.method == "ekf@1" and rec.run["key"]["split"] == "dlsam-1-2"
    for p, b in zip(preds, rec.predictions):
        np.testing.assert_array_equal(b.joints3d, p.joints3d)
    np.testing.assert_array_equal(rec.episodes[1].joints3d, eps[1].joints3d)
    with pytest.raises(StoreError, match=r"2 stored predictions have no episode among the 1 given"):
        export_run_mcap(store, read_record(record_path), tmp_path / "x.mcap", episodes=[_fusion_episode(rng, eid="other")])


def test_a_topic_that_changes_its_joints_is_refused(tmp_path):
    path = tmp_path / "robot.mcap"
    with open(path, "wb") as fh, Writer(fh) as w:
        schema = w.register_msgdef(SKELETON_TYPE, SKELETON_MSGDEF)
        for k, names in enumerate([["a", "b"], ["a", "b", "c"]]):
            w.write_message("/p/ground_truth/joints3d", schema, {
                "header": {"stamp": {"sec": k, "nanosec": 0}, "frame_id": "map"}, "layout": "", "joint_names": names,
                "track_ids": [], "positions": [{"x": 0.0, "y": 0.0, "z": 0.0}] * len(names), "confidence": []},
                log_time=k * 10**9)
    with pytest.raises(DatasetError, match=r"robot\.mcap: topic /p/ground_truth/joints3d at log time 1000000000 ns: "
                                           r"expected 2 joints"):
        read_mcap(path)
