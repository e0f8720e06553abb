"""Agisoft Metashape XML (read only): a camera calibration file or a cameras export.

Two layouts, both read:

- the calibration file (Tools > Camera Calibration > Export, "Agisoft Camera Calibration"):
  ``<calibration>`` with ``<projection>frame</projection>``, ``<width>``, ``<height>``,
  ``<f>``, ``<cx>``, ``<cy>``, ``<b1>``, ``<b2>``, ``<k1>`` .. ``<k4>``, ``<p1>`` .. ``<p4>``;
- the cameras export (File > Export > Export Cameras, "Agisoft XML"): ``<document>`` /
  ``<chunk>`` with ``<sensors>`` (each ``<sensor id type>`` holding a ``<calibration>`` as
  above, its size in ``<resolution width height/>``) and ``<cameras>`` (each ``<camera id
  sensor_id label>`` with a ``<transform>``: 16 numbers, row by row, camera → chunk, camera
  axes x right, y down, z forwards), and optionally the chunk's own ``<transform>``
  (``<rotation>``, ``<translation>``, ``<scale>``: chunk → world, world = s R x + t) and,
  in Metashape 2, a ``<component>`` transform (component → chunk) for the cameras whose
  ``component_id`` names it. camcal composes camera → component → chunk → world.

The camera model (Agisoft Metashape User Manual, Appendix C "Camera models", frame camera;
nerfstudio ``nerfstudio/process_data/metashape_utils.py`` reads cx, cy the same way)::

    x' = x (1 + K1 r² + K2 r⁴ + K3 r⁶ + K4 r⁸) + P1 (r² + 2x²) + 2 P2 x y
    y' = y (1 + K1 r² + K2 r⁴ + K3 r⁶ + K4 r⁸) + P2 (r² + 2y²) + 2 P1 x y
    u  = W / 2 + cx + x' (f + B1) + y' B2
    v  = H / 2 + cy + y' f

so in OpenCV terms: fx = f + b1, fy = f, skew = b2, and OpenCV's p1 is Metashape's P2 and
p2 is P1 (the tangential terms are swapped). cx, cy are offsets from the image centre, in
Metashape's image coordinates where the centre of the top-left pixel is (0.5, 0.5)
(agisoft-llc/metashape-scripts ``src/export_for_gaussian_splatting.py`` samples pixel
centres at ``i + 0.5`` and writes COLMAP's cx as ``cx + width * 0.5``): the OpenCV principal
point is ``W / 2 + cx - 0.5``. K4 (an r⁸ term), P3 and P4 have no OpenCV equivalent and are
refused when non-zero. ``fisheye`` sensors are OpenCV's equidistant model (k1..k4 on the
angle θ), read with no tangential terms.
"""

from __future__ import annotations

import re
from functools import partial
from pathlib import Path
from xml.etree import ElementTree

import numpy as np

from .._checks import check_rotation
from ..intrinsics import Intrinsics
from . import _strict as strict
from ._io import Source
from ._record import Camera, Distortion

NAME = "metashape"
SUFFIXES = (".xml",)
_OFFSET = 0.5
_PROJECTIONS = ("frame", "fisheye")
_IDENTITY = (np.eye(3), np.zeros(3), 1.0)


def sniff(path: Path, text: str) -> bool:
    """True for XML whose root is Metashape's ``<calibration>``, or a ``<document>`` with a ``<chunk>``."""
    body = re.sub(r"^\s*(<\?xml[^>]*\?>)?\s*(<!DOCTYPE[^\[>]*(\[[^\]]*\])?\s*>)?\s*", "", text[:1000])
    return body.startswith("<calibration") or (body.startswith("<document") and "<chunk" in text)


def _parse(text: str, source: Source) -> ElementTree.Element:
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        source.fail(None, "a Metashape XML file has no DOCTYPE or ENTITY declarations; refused")
    try:
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        line = getattr(error, "position", (None,))[0]
        source.fail(f"line {line}" if line else None, f"not valid XML: {error}")


def _number(element: ElementTree.Element, tag: str, source: Source, where: str, default: float | None) -> float:
    child = element.find(tag)
    if child is None:
        if default is None:
            source.fail(f"{where}<{tag}>", "missing")
        return default
    return strict.number(source, (child.text or "").strip(), f"{where}<{tag}>")


def _calibration(
    node: ElementTree.Element, size: tuple[int, int] | None, kind: str, source: Source, where: str
) -> tuple[Intrinsics, Distortion | None]:
    projection = node.findtext("projection", node.get("type", kind) or kind).strip()
    if projection not in _PROJECTIONS:
        source.fail(f"{where}<projection>", f"camcal reads Metashape's frame and fisheye cameras; got {projection!r}")
    resolution = node.find("resolution")
    if node.find("width") is not None or node.find("height") is not None:
        width = strict.pixels(source, _number(node, "width", source, where, None), f"{where}<width>")
        height = strict.pixels(source, _number(node, "height", source, where, None), f"{where}<height>")
    elif resolution is not None:
        width = strict.pixels(source, resolution.get("width", ""), f"{where}<resolution width>")
        height = strict.pixels(source, resolution.get("height", ""), f"{where}<resolution height>")
    elif size is not None:
        width, height = size
    else:
        source.fail(f"{where}<width>", "missing (and no <resolution>)")
    v = {
        tag: _number(node, tag, source, where, 0.0)
        for tag in ("cx", "cy", "b1", "b2", "k1", "k2", "k3", "k4", "p1", "p2", "p3", "p4")
    }
    f = _number(node, "f", source, where, None)
    for tag in ("p3", "p4") + (("k4",) if projection == "frame" else ()):
        if v[tag]:
            source.fail(f"{where}<{tag}>", f"has no OpenCV equivalent; camcal reads {tag} = 0 only, got {v[tag]!r}")
    intrinsics = source.guard(
        where.rstrip(": ") or None,
        lambda: Intrinsics(
            fx=f + v["b1"],
            fy=f,
            cx=width / 2 + v["cx"] - _OFFSET,
            cy=height / 2 + v["cy"] - _OFFSET,
            width=width,
            height=height,
            skew=v["b2"],
        ),
    )
    if projection == "fisheye":
        if v["p1"] or v["p2"]:
            source.fail(f"{where}<p1>", "camcal reads fisheye sensors without tangential distortion (p1 = p2 = 0)")
        return intrinsics, Distortion("equidistant", (v["k1"], v["k2"], v["k3"], v["k4"]))
    if not any(v[k] for k in ("k1", "k2", "k3", "p1", "p2")):
        return intrinsics, None
    # OpenCV (k1, k2, p1, p2, k3): Metashape's P2 is OpenCV's p1, its P1 is OpenCV's p2.
    return intrinsics, Distortion("plumb_bob", (v["k1"], v["k2"], v["p2"], v["p1"], v["k3"]))


def _similarity(node: ElementTree.Element | None, source: Source, where: str) -> tuple[np.ndarray, np.ndarray, float]:
    """``(R, t, s)`` of a ``<transform>`` with ``<rotation>``, ``<translation>``, ``<scale>``: x' = s R x + t."""
    if node is None:
        return np.eye(3), np.zeros(3), 1.0

    def numbers(tag: str, default: np.ndarray) -> np.ndarray:
        """The numbers of ``<tag>``, as many as ``default`` holds and in its shape; ``default``
        when the tag is absent."""
        text = node.findtext(tag)
        if text is None:
            return default
        return np.array(strict.numbers(source, text.split(), f"{where}<{tag}>", default.size)).reshape(default.shape)

    R = numbers("rotation", np.eye(3))
    source.guard(f"{where}<rotation>", lambda: check_rotation(np, np.asarray(R, dtype=np.float64), "the rotation"))
    t = numbers("translation", np.zeros(3))
    scale = node.findtext("scale")
    s = 1.0 if scale is None else strict.number(source, scale.strip(), f"{where}<scale>")
    if s <= 0:
        source.fail(f"{where}<scale>", f"must be positive; got {s!r}")
    return R, t, s


def _components(chunk: ElementTree.Element, source: Source) -> dict[str, tuple[np.ndarray, np.ndarray, float]]:
    """Metashape 2's component transforms (component → chunk), by component id."""
    node = chunk.find("components")
    if node is None:
        return {}
    return {
        c.get("id", ""): _similarity(c.find("transform"), source, f"<component id={c.get('id', '')!r}><transform>")
        for c in node.findall("component")
    }


def _document(root: ElementTree.Element, source: Source, size: tuple[int, int] | None) -> list[Camera]:
    chunk = root.find("chunk")
    if chunk is None:
        source.fail(None, "a Metashape <document> has no <chunk>")
    sensors: dict[str, tuple[str, Intrinsics, Distortion | None]] = {}
    for sensor in chunk.iter("sensor"):
        key = sensor.get("id", "")
        where = f"<sensor id={key!r}>: "
        calibration = sensor.find("calibration")
        if calibration is None:
            continue
        fallback = sensor.find("resolution")
        sensor_size = size
        if fallback is not None:
            sensor_size = (
                strict.pixels(source, fallback.get("width", ""), f"{where}<resolution width>"),
                strict.pixels(source, fallback.get("height", ""), f"{where}<resolution height>"),
            )
        kind = sensor.get("type", "frame") or "frame"
        intrinsics, distortion = _calibration(calibration, sensor_size, kind, source, where)
        sensors[key] = (sensor.get("label") or f"sensor {key}", intrinsics, distortion)
    if not sensors:
        source.fail(None, "no <sensor> with a <calibration> (align the photos in Metashape first)")
    to_world = _similarity(chunk.find("transform"), source, "<chunk><transform>")
    components = _components(chunk, source)
    cameras_node = chunk.find("cameras")
    records: list[Camera] = []
    for camera in [] if cameras_node is None else cameras_node.iter("camera"):
        key = camera.get("sensor_id", "")
        label = camera.get("label") or f"camera {camera.get('id', len(records))}"
        where = f"<camera label={label!r}>"
        if key not in sensors:
            source.fail(where, f"its sensor_id {key!r} names no calibrated <sensor>")
        _, intrinsics, distortion = sensors[key]
        transform = camera.findtext("transform")
        if transform is None:
            records.append(Camera(intrinsics, distortion, name=label, source_format=NAME))
            continue
        T = np.array(strict.numbers(source, transform.split(), f"{where}<transform>", 16)).reshape(4, 4)
        if not np.allclose(T[3], [0.0, 0.0, 0.0, 1.0], rtol=0, atol=1e-12):
            source.fail(f"{where}<transform>", f"the last row must be [0, 0, 0, 1]; got {T[3].tolist()}")
        camera_to_world, centre = T[:3, :3], T[:3, 3]
        for R_, t_, s_ in (components.get(camera.get("component_id", ""), _IDENTITY), to_world):
            camera_to_world, centre = R_ @ camera_to_world, s_ * R_ @ centre + t_
        R = camera_to_world.T
        records.append(
            source.guard(f"{where}<transform>", partial(Camera, intrinsics, distortion, R, -R @ centre, label, NAME))
        )
    if records:
        return records
    return [Camera(i, d, name=label, source_format=NAME) for label, i, d in sensors.values()]


def read(text: str, source: Source, image_size: tuple[int, int] | None = None) -> list[Camera]:
    """One record for a calibration file; one per camera (named by label, posed when aligned)
    for a cameras export, or one per calibrated sensor when it has no cameras."""
    root = _parse(text, source)
    if root.tag == "calibration":
        return [Camera(*_calibration(root, image_size, "frame", source, ""), source_format=NAME)]
    if root.tag == "document":
        return _document(root, source, image_size)
    source.fail(None, f"expected a Metashape <calibration> or <document>, got <{root.tag}>")
