"""The simulated DIGIT tactile sensor: presses the current object where it is asked to.

A real driver (a DIGIT on an arm) can replace this node: it serves ``tactile/probe`` and
publishes every tactile image on ``tactile/image_raw``; nothing downstream knows the images
are rendered.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

from sensor_msgs.msg import Image
from std_msgs.msg import Header

from vamat_common import conversions
from vamat_common.nodes import spin_node
from vamat_common.parameters import described
from vamat_msgs.srv import TactileProbe
from vamat_sensors.core.gel import GelConfig
from vamat_sensors.core.probe_request import ProbeError, validate_probe
from vamat_sensors.core.scene_object import SceneObject
from vamat_sensors.core.tactile import TactileConfig, TactileSensor
from vamat_sensors.core.tactile_shading import ShadingConfig
from vamat_sensors.sensor_node import SimulatedSensorConfig, SimulatedSensorNode


@dataclass(frozen=True)
class TactileNodeConfig(SimulatedSensorConfig):
    """What the tactile node is started with (read-only): the sensors' common fields, then its own."""

    image_width: int = described(
        120, "tactile image width, pixels (TACTO's DIGIT: 120; the DIGIT's QVGA stream: 240)")
    image_height: int = described(
        160, "tactile image height, pixels (TACTO's DIGIT: 160; the DIGIT's QVGA stream: 320)")
    gel_width_m: float = described(
        0.020, "gel extent along the image's x axis, m (TACTO's DIGIT gel: 20 x 30 mm)")
    gel_height_m: float = described(0.030, "gel extent along the image's y axis, m")
    gel_stiffness_pa: float = described(3.0e5, "Young's modulus of the elastomer, Pa")
    gel_thickness_m: float = described(
        0.002, "elastomer thickness, m (with the modulus: the gel's spring rate)")
    min_force_n: float = described(
        0.01, "smallest force a probe may ask for, N (the default gel then presses 0.1 um)")
    max_force_n: float = described(100.0, "largest force a probe may ask for, N (TACTO's range: 0-100 N)")
    max_press_depth_m: float = described(
        0.005, "deepest press the gel allows, m (TACTO's 5 mm); then it bottoms out")
    noise_std: float = described(7.0, "Gaussian pixel noise, levels of 255 (TACTO's DIGIT)")
    surface_tolerance_m: float = described(0.001, "how far a probed point may lie from the surface, m")
    frame_id: str = described("digit_optical_frame", "frame id of the tactile images")

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (self.object_set and self.frame_id):
            raise ValueError("object_set and frame_id must not be empty")
        if not (0 < self.min_force_n < self.max_force_n and self.surface_tolerance_m > 0):
            raise ValueError("need 0 < min_force_n < max_force_n and surface_tolerance_m > 0")
        self.sensor.validate()

    @functools.cached_property
    def gel(self) -> GelConfig:
        """The gel: its image, extent, elastomer and deepest press."""
        return GelConfig(width_px=self.image_width, height_px=self.image_height,
                         width_m=self.gel_width_m, height_m=self.gel_height_m,
                         stiffness_pa=self.gel_stiffness_pa, thickness_m=self.gel_thickness_m,
                         max_press_depth_m=self.max_press_depth_m)

    @functools.cached_property
    def sensor(self) -> TactileConfig:
        """Gel, optics and noise of every probe."""
        return TactileConfig(gel=self.gel, shading=ShadingConfig(noise_std=self.noise_std))


class TactileNode(SimulatedSensorNode):
    """Serves ``tactile/probe`` and publishes every tactile image on ``tactile/image_raw``."""

    config: TactileNodeConfig

    def __init__(self) -> None:
        super().__init__("tactile", TactileNodeConfig)
        self._sensor = TactileSensor(self.config.sensor)
        self._image_pub = self.create_publisher(Image, "tactile/image_raw", 10)
        self.follow_scene()
        self._service = self.serve(TactileProbe, "tactile/probe", self._probe)
        gel = self.config.gel
        self.get_logger().info(
            f"tactile ready: {len(self.objects)} objects of '{self.config.object_set}', "
            f"{gel.width_px}x{gel.height_px} px over {gel.width_m * 1e3:.0f} x {gel.height_m * 1e3:.0f} mm, "
            f"forces up to {self.config.max_force_n} N")

    def _probe(self, request: TactileProbe.Request, response: TactileProbe.Response,
               current: SceneObject) -> TactileProbe.Response:
        try:
            probe = validate_probe(current.mesh, conversions.point_to_array(request.point),
                                   conversions.point_to_array(request.direction), float(request.force_n),
                                   min_force_n=self.config.min_force_n, max_force_n=self.config.max_force_n,
                                   tolerance_m=self.config.surface_tolerance_m)
        except ProbeError as error:
            return self.refuse(response, f"invalid probe: {error}")
        result = self._sensor.probe(current.mesh, current.surface, probe.point_m, probe.direction,
                                    probe.force_n, int(request.seed))
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id=self.config.frame_id)
        response.image = conversions.image_to_msg(result.image, "rgb8", header)
        response.contact = result.contact
        response.press_depth_m = result.press_depth_m
        response.success = True
        response.message = (f"probed {current.object_id}: contact {result.contact}, press "
                            f"{result.press_depth_m * 1e3:.2f} mm over {result.contact_area_m2 * 1e6:.1f} mm2"
                            + ("" if result.force_n >= 0.999 * probe.force_n else
                               f", bottomed out at {result.force_n:.1f} N"))
        self._image_pub.publish(response.image)
        return response


def main(args: list[str] | None = None) -> int:
    return spin_node(TactileNode, args)
