"""The benchmark's timing machinery: stage boundaries, warm-up and frame counts (no speed assertions)."""
import pytest
import torch
from torch import nn

from rgd3d_plugin.profiling import timing
from rgd3d_plugin.profiling.timing import STAGES, StageTimer, time_calls, time_interleaved


class FakeClock:
    """A `time.perf_counter` stand-in that moves only when a fake stage says it took some time."""

    def __init__(self):
        self.seconds = 0.0

    def __call__(self) -> float:
        return self.seconds

    def advance_ms(self, ms: int) -> None:
        self.seconds += ms / 1e3


class Costly(nn.Module):
    """An identity stage that takes `ms` milliseconds on `clock`."""

    def __init__(self, clock: FakeClock, ms: int):
        super().__init__()
        self.clock, self.ms = clock, ms

    def forward(self, x):
        self.clock.advance_ms(self.ms)
        return x


class FakeDetector(nn.Module):
    """The attribute names RadarGaussianDet3D uses, each stage taking a known time on a fake clock."""

    def __init__(self, clock: FakeClock):
        super().__init__()
        self.clock = clock
        self.data_preprocessor = Costly(clock, 2)
        self.pts_voxel_encoder = Costly(clock, 4)
        self.pts_middle_encoder = Costly(clock, 6)
        self.pts_backbone = Costly(clock, 8)
        self.pts_neck = Costly(clock, 10)
        self.pts_bbox_head = Costly(clock, 12)
        self.calls = 0

    def test_step(self, x):
        self.calls += 1
        x = self.data_preprocessor(x)
        x = self.pts_middle_encoder(self.pts_voxel_encoder(x))
        x = self.pts_bbox_head(self.pts_neck(self.pts_backbone(x)))
        self.clock.advance_ms(14)  # decoding + NMS happens after the head's forward
        return x


@pytest.fixture
def clock(monkeypatch):
    """A fake clock patched in as the `time.perf_counter` that the timing module reads."""
    fake = FakeClock()
    monkeypatch.setattr(timing.time, "perf_counter", fake)
    return fake


def test_stage_timer_attributes_time_to_the_right_stage(clock):
    model = FakeDetector(clock)
    with StageTimer(model, torch.device("cpu")) as timer:
        for _ in range(3):
            timer.run(lambda: model.test_step(1))
    ms = timer.mean_ms()
    assert list(ms) == list(STAGES) and timer.frames == 3 and model.calls == 3
    # 'backbone + neck' runs from the backbone's start to the head's start: 8 + 10 ms.
    expected = {"preprocess": 2, "encoder": 4, "splat": 6, "backbone + neck": 18, "head": 12, "decoding + NMS": 14}
    assert ms == pytest.approx(expected, abs=1e-9)
    assert not model.pts_bbox_head._forward_hooks  # hooks removed on exit


def test_stage_timer_reports_missing_stages_as_zero(clock):
    model = FakeDetector(clock)
    model.pts_middle_encoder = None
    model.test_step = lambda x: model.pts_bbox_head(model.pts_backbone(model.pts_voxel_encoder(x)))
    with StageTimer(model, torch.device("cpu")) as timer:
        timer.run(lambda: model.test_step(1))
    assert timer.mean_ms()["splat"] == 0.0 and timer.mean_ms()["preprocess"] == 0.0


def test_time_calls_counts_warmup_and_frames():
    seen = []
    times = time_calls(seen.append, [1, 2, 3], torch.device("cpu"), warmup=5)
    assert seen == [1, 2, 3, 1, 2] + [1, 2, 3] and len(times) == 3 and all(t >= 0 for t in times)
    with pytest.raises(ValueError, match="at least one input"):
        time_calls(seen.append, [], torch.device("cpu"), warmup=0)


def test_time_interleaved_alternates_frame_by_frame():
    order = []
    a, b = (lambda x: order.append(("a", x))), (lambda x: order.append(("b", x)))
    times = time_interleaved([a, b], [[1, 2], [7, 8, 9]], torch.device("cpu"), warmup=1)
    assert order == [("a", 1), ("b", 7), ("a", 1), ("b", 7), ("a", 2), ("b", 8), ("b", 9)]
    assert [len(t) for t in times] == [2, 3]
    with pytest.raises(ValueError, match="one non-empty input list per function"):
        time_interleaved([a], [[]], torch.device("cpu"), warmup=0)


def test_fastest_counts_calls_and_returns_the_best(monkeypatch):
    calls, clock = [], iter([0.0, 5.0, 10.0, 12.0, 20.0, 23.0])  # durations 5, 2, 3
    monkeypatch.setattr(timing.time, "perf_counter", lambda: next(clock))
    assert timing.fastest(lambda: calls.append(1), 3) == 2.0
    assert len(calls) == 4  # one warm-up call, then three timed
    with pytest.raises(ValueError, match="reps must be >= 1, got 0"):
        timing.fastest(lambda: None, 0)
