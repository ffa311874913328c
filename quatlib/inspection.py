"""Writing rotation matrices down by inspection: say where each axis goes, then check it.

`from_axis_images` turns the images of X, Y, Z (``"+y"``, ``"-x"``, ...) into the matrix whose
columns they are; `det_exact` computes det M exactly for integer matrices, so a mirror image
(det -1) shows at once. Neither knows which matrices are rotations of the cube: that is the
exercise.
"""

import re

import numpy as np

from .validation import as_array

__all__ = ["det_exact", "from_axis_images"]


def det_exact(M):
    """det M = (M e_x × M e_y) · M e_z, for one matrix or a stack: exact for integers.

    It is +1 when the images of X, Y, Z still form a right-handed triad. Integer entries
    give an exact integer (entries beyond 2**20 are multiplied as Python integers; a det
    beyond int64 comes back as the nearest float). Other real entries give float64, from M
    scaled by a power of 2, so that no intermediate overflows or underflows: a det beyond
    float64 is ±inf. Bad input raises ValueError, as everywhere in quatlib.

    Examples
    --------
    >>> det_exact([[0, 1, 0], [1, 0, 0], [0, 0, 1]])    # swap X and Y: a mirror image
    np.int64(-1)
    """
    try:
        a = None if isinstance(M, np.ma.MaskedArray) else np.asarray(M)
    except ValueError:                                     # ragged: as_array says so
        a = None
    if a is not None and a.dtype.kind in "iu" and a.ndim >= 2 and a.shape[-2:] == (3, 3):
        if a.size == 0 or np.abs(a.astype(object)).max() < 2**20:
            a = a.astype(np.int64)
            return _det(a)
        exact = _det(a.astype(object))                      # Python integers: exact
        big = np.abs(exact) > np.iinfo(np.int64).max
        return exact.astype(np.float64 if np.any(big) else np.int64)
    a = as_array(M, "a 3×3 matrix", (3, 3))
    _, exponent = np.frexp(np.abs(a).max(axis=(-2, -1), initial=0))
    with np.errstate(over="ignore", under="ignore"):
        return np.ldexp(_det(np.ldexp(a, -exponent[..., None, None])), 3 * exponent)


def _det(M):
    return np.einsum("...i,...i", np.cross(M[..., :, 0], M[..., :, 1]), M[..., :, 2])


_LABEL = re.compile(r"\s*([+-]?)\s*([xyz])\s*", re.IGNORECASE)


def from_axis_images(images):
    """The matrix that sends X, Y, Z to the given signed axes: the images are its columns.

    This is how the matrices are found by inspection: say where each axis goes.
    Nothing is checked beyond the labels, so a wrong guess (two images on one axis,
    or a mirror image) shows up when you test M Mᵀ = I and det M = +1.

    Parameters
    ----------
    images : sequence of 3 str, or a nested sequence of them, shape (..., 3)
        Labels ``"+x"``, ``"-y"``, ``"z"`` (sign optional, case ignored).

    Returns
    -------
    M : ndarray of int, shape (..., 3, 3)

    Examples
    --------
    A quarter-turn +90° about +z sends X to +Y and Y to -X:

    >>> from_axis_images(["+y", "-x", "+z"])
    array([[ 0, -1,  0],
           [ 1,  0,  0],
           [ 0,  0,  1]])
    """
    labels = np.asarray(images, dtype=object)
    if labels.shape[-1:] != (3,):
        raise ValueError("expected the images of X, Y, Z, three labels like '+x' or '-z' "
                         f"(or a stack of such triples); got shape {labels.shape}")
    M = np.zeros(labels.shape + (3,), dtype=int)           # (..., image of X/Y/Z, component)
    for index, label in np.ndenumerate(labels):
        match = _LABEL.fullmatch(label) if isinstance(label, str) else None
        if match is None:
            item = index[:-1] if len(index) > 2 else index[0]
            where = f"item {item}, " if len(index) > 1 else ""
            raise ValueError(f"expected an axis label like '+x', '-y' or 'z'; got {label!r} "
                             f"({where}image of {'XYZ'[index[-1]]})")
        sign, axis = match.groups()
        M[index + ("xyz".index(axis.lower()),)] = -1 if sign == "-" else 1
    return np.swapaxes(M, -1, -2)
