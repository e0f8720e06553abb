"""Interoperability with kornia's ``PinholeCamera`` (torch and kornia load only here).

kornia's pixel coordinates put pixel centres at integers, as OpenCV does (its
``create_meshgrid(normalized_coordinates=False)`` yields 0 … W-1), so an ``Intrinsics`` in the
"opencv" pixel convention maps onto kornia's ``K`` unchanged (docs/conventions.md, "kornia").
"""

from __future__ import annotations

from typing import Any

from ._backend import Array, coerce, is_torch
from ._checks import check_intrinsics, check_rank, check_shape
from .errors import CamcalError
from .intrinsics import Intrinsics

__all__ = ["from_kornia", "to_kornia"]


def to_kornia(K: Intrinsics, extrinsics: Array | None = None) -> Any:
    """A ``kornia.geometry.camera.PinholeCamera`` for camera ``K`` (OpenCV pixel convention).

    kornia cameras have one batch dimension: a batch of shape ``(*)`` becomes ``B = prod(*)``
    cameras (one camera: ``B = 1``). ``extrinsics``: world → camera in the OpenCV frame,
    ``(*, 4, 4)``, identity when omitted. Numpy input becomes float64 CPU tensors; torch input
    keeps its dtype and device.

    >>> cam = to_kornia(Intrinsics(500.0, 500.0, 319.5, 239.5, 640, 480))
    >>> cam.intrinsics.shape, float(cam.fx[0])
    (torch.Size([1, 4, 4]), 500.0)
    """
    check_intrinsics(K)
    import torch
    from kornia.geometry.camera import PinholeCamera

    names = ["fx", "fy", "cx", "cy", "width", "height", "skew"]
    values = [getattr(K, n) for n in names]
    if not any(is_torch(v) for v in values):
        values = [torch.as_tensor(v, dtype=torch.float64) for v in values]
    _, arrays = coerce(values, names)
    fx, fy, cx, cy, w, h, s = (a.reshape(-1) for a in torch.broadcast_tensors(*arrays))
    batch = fx.shape[0]
    intrinsics = torch.zeros(batch, 4, 4, dtype=fx.dtype, device=fx.device)
    intrinsics[:, 0, 0], intrinsics[:, 0, 1], intrinsics[:, 0, 2] = fx, s, cx
    intrinsics[:, 1, 1], intrinsics[:, 1, 2] = fy, cy
    intrinsics[:, 2, 2] = intrinsics[:, 3, 3] = 1.0
    if extrinsics is None:
        pose = torch.eye(4, dtype=fx.dtype, device=fx.device).expand(batch, 4, 4).clone()
    else:
        _, (given, _) = coerce([extrinsics, fx], ["extrinsics", "fx"])
        check_shape(given, (4, 4), "extrinsics")
        pose = given.to(dtype=fx.dtype).reshape(-1, 4, 4)  # type: ignore[union-attr]  # torch: fx is a tensor
        if pose.shape[0] == 1:
            pose = pose.expand(batch, 4, 4)
        if pose.shape[0] != batch:
            raise CamcalError(f"extrinsics must hold {batch} matrices for {batch} cameras; got {pose.shape[0]}")
    return PinholeCamera(intrinsics, pose, h, w)


def from_kornia(camera: Any) -> Intrinsics:
    """The :class:`Intrinsics` (OpenCV pixel convention, batch ``(B,)``) of a kornia camera.

    >>> from_kornia(to_kornia(Intrinsics(500.0, 510.0, 319.5, 239.5, 640, 480))).fy
    tensor([510.], dtype=torch.float64)
    """
    k: Any = getattr(camera, "intrinsics", None)
    check_rank(k, 2, "camera.intrinsics", "(B, 4, 4)")
    check_shape(k, (4, 4), "camera.intrinsics")
    return Intrinsics.from_matrix(k[..., :3, :3], camera.width, camera.height)
