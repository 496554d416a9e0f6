"""The simulated impact microphone: strikes the current object where it is asked to and records it.

A real rig (a solenoid striker and a microphone) can replace this node: it serves
``impact_audio/probe`` and publishes every clip on ``impact_audio/audio``. The modes of each
object are computed in the background when ``scene/object`` announces it (cached on disk), so
the node keeps answering while an analysis runs.
"""

from __future__ import annotations

import functools
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_common.nodes import spin_node
from vamat_common.parameters import described
from vamat_msgs.msg import AudioClip
from vamat_msgs.srv import ImpactProbe
from vamat_sensors.core.impact_sound import StrikeConfig, synthesize_strike
from vamat_sensors.core.modal_analysis import ModalAnalysisError, ModalCache, ModalModel
from vamat_sensors.core.probe_request import ProbeError, validate_probe
from vamat_sensors.core.scene_object import SceneObject
from vamat_sensors.sensor_node import SimulatedSensorConfig, SimulatedSensorNode


@dataclass(frozen=True)
class ImpactAudioNodeConfig(SimulatedSensorConfig):
    """What the impact-audio node is started with (read-only): the sensors' common fields, then its own."""

    resolution: int = described(
        24, "voxels along the object's longest extent for the modal analysis (ObjectFolder: 32)")
    max_dofs: int = described(12000, "coarsen bulky objects to at most this many FEM DOFs (0: never)")
    n_modes: int = described(40, "elastic modes computed per object (those in 20 Hz - 20 kHz are kept)")
    duration_s: float = described(2.0, "clip length, s (ObjectFolder 2.0 renders 2 s)")
    sample_rate_hz: int = described(44100, "microphone sample rate, Hz")
    snr_db: float = described(40.0, "clip RMS over microphone-noise RMS, dB")
    min_force_n: float = described(
        0.01, "smallest peak force a strike may ask for, N (a hundredth of a fingertip tap)")
    max_force_n: float = described(100.0, "largest peak force a strike may ask for, N")
    surface_tolerance_m: float = described(0.001, "how far a struck point may lie from the surface, m")
    cache_dir: str = described(
        "", "where modes are cached; empty: $VAMAT_CACHE_DIR/modal or ~/.cache/vamat/modal")
    analysis_wait_s: float = described(
        20.0, "how long a strike waits for a running modal analysis before refusing, s")
    frame_id: str = described("microphone", "frame id of the published clips")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.object_set and self.frame_id):
            raise ValueError("object_set and frame_id must not be empty")
        if self.resolution < 2 or self.n_modes < 1 or self.max_dofs < 0:
            raise ValueError("resolution must be >= 2, n_modes >= 1 and max_dofs >= 0")
        if not (0 < self.min_force_n < self.max_force_n and self.surface_tolerance_m > 0
                and self.analysis_wait_s >= 0):
            raise ValueError(
                "need 0 < min_force_n < max_force_n, surface_tolerance_m > 0, analysis_wait_s >= 0")
        self.strike.validate()

    @functools.cached_property
    def strike(self) -> StrikeConfig:
        """How clips are rendered."""
        return StrikeConfig(sample_rate_hz=self.sample_rate_hz, duration_s=self.duration_s,
                            snr_db=self.snr_db)

    @property
    def modal_cache_dir(self) -> Path | None:
        """The modal cache directory (``~`` expanded), None for the default."""
        return Path(self.cache_dir).expanduser() if self.cache_dir else None


class ImpactAudioNode(SimulatedSensorNode):
    """Serves ``impact_audio/probe`` and publishes every clip on ``impact_audio/audio``."""

    config: ImpactAudioNodeConfig

    def __init__(self) -> None:
        super().__init__("impact_audio", ImpactAudioNodeConfig)
        self._cache = ModalCache(self.config.modal_cache_dir)
        self._analysis = ThreadPoolExecutor(max_workers=1, thread_name_prefix="modal_analysis")
        self._modes: dict[str, Future[ModalModel]] = {}  # the current object's analysis, by id
        self._audio_pub = self.create_publisher(AudioClip, "impact_audio/audio", 10)
        self.follow_scene()
        self._service = self.serve(ImpactProbe, "impact_audio/probe", self._strike)
        self.get_logger().info(
            f"impact_audio ready: {len(self.objects)} objects of '{self.config.object_set}', "
            f"resolution {self.config.resolution}, {self.config.n_modes} modes, modes cached in "
            f"{self._cache.directory}")

    def on_new_object(self, scene_object: SceneObject) -> None:
        """Analyse the new object's modes in the background (from the cache when known)."""
        for future in self._modes.values():
            future.cancel()  # the previous object's analysis, unless it already runs
        future = self._analysis.submit(self._cache.modes, scene_object.mesh, scene_object.physical,
                                       self.config.resolution, self.config.n_modes,
                                       max_dofs=self.config.max_dofs)
        future.add_done_callback(lambda done: self._report_analysis(scene_object.object_id, done))
        self._modes = {scene_object.object_id: future}
        self.get_logger().info(f"analysing the modes of {scene_object.object_id}")

    def _report_analysis(self, object_id: str, future: Future[ModalModel]) -> None:
        if future.cancelled():
            return
        error = future.exception()
        if error is not None:
            self.get_logger().error(f"modal analysis of {object_id} failed: {error!r}")
            return
        model = future.result()
        self.get_logger().info(f"{object_id}: {model.n_modes} audible modes, "
                               f"{model.frequencies_hz.min(initial=0):.0f}-"
                               f"{model.frequencies_hz.max(initial=0):.0f} Hz")

    def _strike(self, request: ImpactProbe.Request, response: ImpactProbe.Response,
                current: SceneObject) -> ImpactProbe.Response:
        scene_object, future = current, self._modes[current.object_id]
        try:
            probe = validate_probe(scene_object.mesh, conversions.point_to_array(request.point),
                                   conversions.point_to_array(request.direction), float(request.force_n),
                                   min_force_n=self.config.min_force_n, max_force_n=self.config.max_force_n,
                                   tolerance_m=self.config.surface_tolerance_m)
        except ProbeError as error:
            return self.refuse(response, f"invalid strike: {error}")
        try:
            model = future.result(timeout=self.config.analysis_wait_s)
        except FutureTimeout:
            return self.refuse(response, f"{scene_object.object_id} is still being analysed; try again")
        except ModalAnalysisError as error:
            return self.refuse(response, f"no modes for {scene_object.object_id}: {error}")
        if model.n_modes == 0:
            return self.refuse(response, f"{scene_object.object_id} has no mode in the audible band")
        strike = synthesize_strike(model, scene_object.physical, probe.point_m, probe.direction,
                                   probe.force_n, self.config.strike, np.random.default_rng(request.seed))
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.config.frame_id)
        response.audio = conversions.audio_to_msg(strike.samples, self.config.strike.sample_rate_hz, header)
        response.success = True
        response.message = (f"struck {scene_object.object_id} with {probe.force_n:g} N: contact "
                            f"{strike.contact_duration_s * 1e6:.0f} us, {model.n_modes} modes")
        self._audio_pub.publish(response.audio)
        return response

    def destroy_node(self) -> None:
        self._analysis.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return spin_node(ImpactAudioNode, args)
