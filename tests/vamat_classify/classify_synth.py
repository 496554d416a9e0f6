"""Test-only synthetic cell bags where material is learnable (until the simulators feed real ones).

Each material gets its own colour and stripe frequency in images and its own decaying partials
in audio; objects of a material vary a little, samples of an object vary by noise. Written with
rosbags exactly as the recorder's bags are laid out: cell/episode, scene/ground_truth and
cell/samples/<modality>.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from vamat_classify.core.preprocess import PreprocessConfig

AUDIO_RATE_HZ = 16000
IMAGE_PX = 40
#: The study's six materials, as test data: the classifiers learn their label set from the bags.
MATERIALS: tuple[str, ...] = ("ceramic", "iron", "plastic", "polycarbonate", "steel", "wood")


def installed_typestore() -> Any:
    """Return a Jazzy typestore with the installed vamat_msgs registered, to write bags with."""
    from ament_index_python.packages import get_package_share_directory

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict = {}
    for path in sorted((Path(get_package_share_directory("vamat_msgs")) / "msg").glob("*.msg")):
        types.update(get_types_from_msg(path.read_text(), f"vamat_msgs/msg/{path.stem}"))
    store.register(types)
    return store


def tiny_preprocess(modality: str) -> PreprocessConfig:
    """A very small input size so that tests train in seconds on shared CPUs."""
    return PreprocessConfig(modality, resize_px=36, crop_px=32, sample_rate_hz=AUDIO_RATE_HZ,
                            duration_s=0.25, n_fft=256, hop_length=64, n_mels=32,
                            time_mask_frames=4, freq_mask_bins=3).validate()


def synthetic_image(material: int, rng: np.random.Generator, touch: bool = False) -> np.ndarray:
    hue = np.array([[220, 60, 60], [60, 60, 60], [60, 200, 60], [200, 200, 230], [150, 150, 170],
                    [150, 90, 30], [40, 160, 230]], dtype=np.float64)[material % 7]
    y, x = np.mgrid[0:IMAGE_PX, 0:IMAGE_PX]
    stripes = np.sin(2 * np.pi * (material + 1) * (x if touch else x + y) / IMAGE_PX + rng.uniform(0, 6.3))
    noise = rng.normal(0, 12, (IMAGE_PX, IMAGE_PX, 3))
    image = hue[None, None, :] * (0.8 + 0.2 * stripes[:, :, None]) + noise
    return np.clip(image, 0, 255).astype(np.uint8)


def synthetic_clip(material: int, rng: np.random.Generator) -> np.ndarray:
    t = np.arange(int(0.25 * AUDIO_RATE_HZ)) / AUDIO_RATE_HZ
    base_hz = 400.0 * (1.45 ** material) * rng.uniform(0.97, 1.03)
    decay = 8.0 + 6.0 * material
    clip = sum(np.exp(-decay * k * t) * np.sin(2 * np.pi * base_hz * k * t) / k for k in (1, 2.7))
    return (0.5 * clip + rng.normal(0, 0.01, t.size)).astype(np.float32)


def _header(store: Any, stamp_ns: int) -> Any:
    time = store.types["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
    return store.types["std_msgs/msg/Header"](stamp=time, frame_id="object")


def sample_message(store: Any, modality: str, episode_id: str, index: int, array: np.ndarray,
                   stamp_ns: int, strategy: str = "random") -> Any:
    """Build a vamat_msgs/Sample (rosbags type) holding an rgb8 image or a mono clip."""
    t = store.types
    header = _header(store, stamp_ns)
    point = t["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0)
    pose = t["geometry_msgs/msg/Pose"](position=point, orientation=t["geometry_msgs/msg/Quaternion"](
        x=0.0, y=0.0, z=0.0, w=1.0))
    image = t["sensor_msgs/msg/Image"](header=header, height=0, width=0, encoding="", is_bigendian=0,
                                      step=0, data=np.zeros(0, np.uint8))
    audio = t["vamat_msgs/msg/AudioClip"](header=header, sample_rate=0, channels=1,
                                          samples=np.zeros(0, np.float32))
    if modality == "audio":
        audio = t["vamat_msgs/msg/AudioClip"](header=header, sample_rate=AUDIO_RATE_HZ, channels=1,
                                              samples=np.asarray(array, np.float32))
    else:
        h, w, _ = array.shape
        image = t["sensor_msgs/msg/Image"](header=header, height=h, width=w, encoding="rgb8", is_bigendian=0,
                                          step=w * 3, data=np.ascontiguousarray(array).reshape(-1))
    return t["vamat_msgs/msg/Sample"](
        header=header, episode_id=episode_id, index=index, modality=modality, strategy=strategy, pose=pose,
        point=point, direction=t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=1.0), force_n=0.0,
        image=image, audio=audio)


def object_info(store: Any, object_id: str, category: str, stamp_ns: int) -> Any:
    """Build a vamat_msgs/ObjectInfo (rosbags type) with an empty mesh."""
    t = store.types
    mesh = t["shape_msgs/msg/Mesh"](triangles=[], vertices=[])
    return t["vamat_msgs/msg/ObjectInfo"](header=_header(store, stamp_ns), object_id=object_id,
                                          name=object_id, category=category, mesh=mesh, bounding_radius_m=0.1)


def write_synthetic_bag(path: Path, *, objects_per_material: int = 3, samples_per_modality: int = 4,
                        seed: int = 0, strategies: tuple[str, ...] = ("random",),
                        categories: tuple[str, ...] = (),
                        materials: tuple[str, ...] = MATERIALS) -> dict[str, str]:
    """Write a bag with one episode per (object, strategy); return object id -> material.

    With ``categories``, each object is announced on scene/object, object k of a material in
    category ``categories[k % len(categories)]``.
    """
    rng = np.random.default_rng(seed)
    store = installed_typestore()
    truth: dict[str, str] = {}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {name: writer.add_connection(topic, msgtype, typestore=store) for name, topic, msgtype in (
            ("episode", "/cell/episode", "vamat_msgs/msg/EpisodeEvent"),
            ("label", "/scene/ground_truth", "vamat_msgs/msg/MaterialLabel"),
            ("object", "/scene/object", "vamat_msgs/msg/ObjectInfo"),
            *((m, f"/cell/samples/{m}", "vamat_msgs/msg/Sample") for m in ("vision", "touch", "audio")))}
        stamp = 10**9
        for material_index, material in enumerate(materials):
            for k in range(objects_per_material):
                object_id = f"synth_{material}_{k}"
                truth[object_id] = material
                label = store.types["vamat_msgs/msg/MaterialLabel"](
                    header=_header(store, stamp), object_id=object_id, material=material)
                writer.write(conns["label"], stamp, store.serialize_cdr(label, label.__msgtype__))
                if categories:
                    info = object_info(store, object_id, categories[k % len(categories)], stamp)
                    writer.write(conns["object"], stamp, store.serialize_cdr(info, info.__msgtype__))
                for strategy in strategies:
                    episode_id = f"ep_{object_id}_{strategy}"
                    for event in (0, 1):
                        if event == 1:
                            for modality in ("vision", "touch", "audio"):
                                for index in range(samples_per_modality):
                                    array = (synthetic_clip(material_index, rng) if modality == "audio" else
                                             synthetic_image(material_index, rng, modality == "touch"))
                                    stamp += 1000
                                    msg = sample_message(store, modality, episode_id, index, array, stamp,
                                                         strategy)
                                    writer.write(conns[modality], stamp,
                                                 store.serialize_cdr(msg, msg.__msgtype__))
                        stamp += 1000
                        n = samples_per_modality * event
                        msg = store.types["vamat_msgs/msg/EpisodeEvent"](
                            header=_header(store, stamp), episode_id=episode_id, object_id=object_id,
                            strategy=strategy, event=event, n_vision=n, n_touch=n, n_audio=n, message="",
                            stop_reason="plan" if event == 1 else "", cost_s=0.0)
                        writer.write(conns["episode"], stamp, store.serialize_cdr(msg, msg.__msgtype__))
    return truth
