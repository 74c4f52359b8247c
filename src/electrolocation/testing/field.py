"""The field-model contract."""

from __future__ import annotations

import numpy as np

from ..errors import ElectrolocationError
from ..field.base import FieldModel
from ..sensor import RingSensor

__all__ = ["check_field_model"]

#: Candidate poses tried when none are given: the first ones with room around the sensor.
_CANDIDATES = np.array([
    [0.0, 0.0, 0.0], [0.0, 0.02, 0.3], [0.01, -0.015, -0.5], [0.03, 0.01, 1.2],
    [-0.02, 0.0, 2.5], [0.3, 0.0, 0.0], [0.5, 0.1, 0.2], [-0.3, -0.1, -0.2], [1.0, 0.0, 0.0],
    [0.0, 0.1, 0.0], [0.05, 0.12, 0.4], [0.0, -0.1, 0.0], [0.05, -0.12, -0.4],
])


def _free_poses(model: FieldModel, sensor: RingSensor, margin: float) -> np.ndarray:
    gaps = np.asarray(model.clearance(_CANDIDATES, sensor.radius))
    poses = _CANDIDATES[gaps > margin]
    if poses.shape[0] < 2:
        raise AssertionError(
            "check_field_model: fewer than two of the default poses lie in free water with "
            f"{margin} m to spare; pass poses=... (shape (K, 3), K ≥ 2)")
    return poses[:4]  # the first four with room


def _raises_package_error(call, what: str) -> None:
    try:
        call()
    except ElectrolocationError:
        return
    except Exception as error:  # the contract: the package's own errors, nothing else
        raise AssertionError(f"{what} raised {type(error).__name__}: {error} — expected an "
                             "electrolocation error naming the parameter") from error
    raise AssertionError(f"{what} was accepted; it must raise an electrolocation error")


def check_field_model(model: FieldModel, *, sensor: RingSensor | None = None,
                      poses: np.ndarray | None = None, rtol: float = 1e-9,
                      margin: float = 0.02) -> None:
    """Assert the :class:`~electrolocation.field.FieldModel` contract.

    Checked: the protocol's methods exist; images have shape ``(..., m)`` for any batch shape,
    are real and finite; a batch equals its poses one at a time; images are linear in the
    source current (the fields are linear); a heading and the same heading plus 2π give the
    same image; clearances have the batch shape, are finite and shrink as the disc grows by
    exactly the growth; non-finite poses, poses of the wrong size and a negative radius raise
    the package's own errors.

    Parameters
    ----------
    model : FieldModel
        The implementation under test.
    sensor : RingSensor, optional
        The sensor (default: :class:`~electrolocation.sensor.RingSensor` ()).
    poses : array_like, shape ``(K, 3)``, optional
        Poses in free water, ``K ≥ 2`` (default: chosen among a few candidates with ``margin``
        of clearance).
    rtol : float
        Relative tolerance of the batched-versus-single and linearity comparisons.
    margin : float
        Clearance (m) the default poses keep from every boundary.

    Raises
    ------
    AssertionError
        Naming the clause that failed.
    """
    for name in ("image", "clearance"):
        if not callable(getattr(model, name, None)):
            raise AssertionError(f"check_field_model: the model has no method {name}()")
    sensor = sensor or RingSensor()
    m = sensor.receptors
    poses = (_free_poses(model, sensor, margin) if poses is None
             else np.asarray(poses, dtype=float).reshape(-1, 3))
    if poses.shape[0] < 2:
        raise AssertionError("check_field_model: give at least two poses")
    k = poses.shape[0]

    images = np.asarray(model.image(sensor, poses))
    if images.shape != (k, m):
        raise AssertionError(f"image of {k} poses has shape {images.shape}, expected {(k, m)}")
    if np.iscomplexobj(images) or not np.all(np.isfinite(images)):
        raise AssertionError("images must be real and finite")
    scale = float(np.max(np.abs(images))) or 1.0
    if scale == 0.0:
        raise AssertionError("every image is zero: the model sees no environment")
    atol = rtol * scale
    single = np.stack([np.asarray(model.image(sensor, pose)) for pose in poses])
    if single.shape != (k, m):
        raise AssertionError(f"image of one pose (shape (3,)) must have shape ({m},), got "
                             f"{single.shape[1:]}")
    np.testing.assert_allclose(single, images, rtol=rtol, atol=atol,
                               err_msg="a batch of poses must equal its poses one at a time")
    grid = np.asarray(model.image(sensor, np.stack([poses[:2], poses[:2][::-1]])))
    if grid.shape != (2, 2, m):
        raise AssertionError(f"image of a (2, 2, 3) batch has shape {grid.shape}, expected "
                             f"{(2, 2, m)}")
    np.testing.assert_allclose(grid[1, 0], images[1], rtol=rtol, atol=atol,
                               err_msg="a (2, 2, 3) batch must keep its poses' order")
    doubled = RingSensor(receptors=m, radius=sensor.radius, current=2.0 * sensor.current)
    np.testing.assert_allclose(np.asarray(model.image(doubled, poses)), 2.0 * images,
                               rtol=max(rtol, 1e-9), atol=2 * atol,
                               err_msg="images must be linear in the source current")
    turned = poses + np.array([0.0, 0.0, 2.0 * np.pi])
    np.testing.assert_allclose(np.asarray(model.image(sensor, turned)), images,
                               rtol=max(rtol, 1e-7), atol=max(atol, 1e-7 * scale),
                               err_msg="a heading and the same heading + 2π must give one image")

    gaps = np.asarray(model.clearance(poses, sensor.radius))
    if gaps.shape != (k,) or not np.all(np.isfinite(gaps)):
        raise AssertionError(f"clearance of {k} poses must be finite with shape ({k},), got "
                             f"{gaps.shape}")
    grown = np.asarray(model.clearance(poses, sensor.radius + 0.005))
    np.testing.assert_allclose(gaps - grown, 0.005, atol=1e-9,
                               err_msg="a disc 5 mm larger must have 5 mm less clearance")

    _raises_package_error(lambda: model.image(sensor, np.array([[0.0, np.nan, 0.0]])),
                          "image() of a NaN pose")
    _raises_package_error(lambda: model.image(sensor, np.zeros((2, 2))),
                          "image() of poses with 2 values each")
    _raises_package_error(lambda: model.clearance(poses, -1.0),
                          "clearance() with radius −1")
