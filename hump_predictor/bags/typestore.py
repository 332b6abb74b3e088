"""The message types of a bag: rosbags' ROS 2 Jazzy store plus the hump_predictor_msgs types.

The five types are parsed from the ``.msg`` files of hump_predictor_msgs (see
:func:`find_msg_dir`); rosbags computes from them the message definitions (``ros2msg``,
with dependencies) and the RIHS01 type hashes that rosidl generates for the same files, so
``ros2 bag info`` and ``ros2 bag play`` of a real Jazzy installation accept the bags.
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hump_predictor.checks import InputError
from hump_predictor.interface import PACKAGE, ROLE_TYPES, MessageFactory

MSG_DIR = Path(__file__).resolve().parents[2] / "msg_defs" / "msg"
"""The .msg files in a source checkout; used only when no installed hump_predictor_msgs has
them (the path exists only when this module runs from the checkout)."""


def _msg_dir_candidates() -> list[Path]:
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    shares = [Path(p) / "share" / PACKAGE / "msg" for p in [*prefixes, sys.prefix]]
    return [*shares, MSG_DIR]


def find_msg_dir(msg_dir: str | Path | None = None) -> Path:
    """The directory of the hump_predictor_msgs ``.msg`` files.

    Parameters
    ----------
    msg_dir : str or Path, optional
        Explicit directory.  By default ``share/hump_predictor_msgs/msg`` of an installed
        prefix (``AMENT_PREFIX_PATH``, then this interpreter's prefix), else
        :data:`MSG_DIR` of the source checkout.
    """
    candidates = [Path(msg_dir)] if msg_dir is not None else _msg_dir_candidates()
    for path in candidates:
        if all((path / f"{t.rsplit('/', 1)[1]}.msg").is_file() for t in ROLE_TYPES.values()):
            return path.resolve()
    raise InputError(
        "msg_dir",
        str(candidates[0]) if msg_dir is not None else [str(c) for c in candidates],
        "directory",
        "a directory holding "
        + ", ".join(f"{t.rsplit('/', 1)[1]}.msg" for t in ROLE_TYPES.values()),
    )


@functools.lru_cache(maxsize=4)
def _typestore(msg_dir: Path) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for msgtype in ROLE_TYPES.values():
        path = msg_dir / f"{msgtype.rsplit('/', 1)[1]}.msg"
        try:
            types.update(get_types_from_msg(path.read_text(encoding="utf-8"), msgtype))
        except Exception as err:  # a parse error of rosbags names the line
            raise InputError(
                "msg_dir", str(path), "file", f"a valid ROS 2 .msg definition ({err})"
            ) from None
    store.register(types)
    return store


def typestore(msg_dir: str | Path | None = None) -> Any:
    """rosbags' ROS 2 Jazzy typestore with the five hump_predictor_msgs types registered.

    Parameters
    ----------
    msg_dir : str or Path, optional
        Where the ``.msg`` files are (see :func:`find_msg_dir`).

    Returns
    -------
    rosbags.typesys.store.Typestore
        Cached per directory; computes the message definitions and RIHS01 type hashes.
    """
    return _typestore(find_msg_dir(msg_dir))


def _float_array(values: np.ndarray) -> np.ndarray:
    # rosbags serialises a float64[] field from a contiguous numpy array
    return np.ascontiguousarray(values, dtype=np.float64)


def _byte_array(code: bytes) -> np.ndarray:
    # rosbags serialises a uint8[] field from a numpy uint8 array
    return np.frombuffer(code, dtype=np.uint8).copy()


def message_factory(store: Any | None = None) -> MessageFactory:
    """The classes of ``store`` (:func:`typestore` by default) for the interface's mappings:
    ``to_message(value, message_factory(store))`` is a rosbags message."""
    store = typestore() if store is None else store
    return MessageFactory(types=store.types, float_array=_float_array, byte_array=_byte_array)
