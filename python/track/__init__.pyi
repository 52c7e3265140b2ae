# Type stubs of the Python package `track` (see docs/python.md).
import os
from typing import Any, Dict, Iterator, KeysView, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

TRACK_COLUMNS: tuple[str, ...]
POSE_COLUMNS: tuple[str, ...]

PathLike = Union[str, os.PathLike[str]]
ArrayLike = npt.ArrayLike
Overrides = Union[Mapping[str, Any], Sequence[str]]

class Table:
    """Columns of equal length by name; `table["x"]` is a numpy array."""

    def __init__(self, columns: Mapping[str, np.ndarray]) -> None: ...
    @property
    def columns(self) -> tuple[str, ...]: ...
    def __getitem__(self, name: str) -> np.ndarray: ...
    def __contains__(self, name: object) -> bool: ...
    def __iter__(self) -> Iterator[str]: ...
    def keys(self) -> KeysView[str]: ...
    def __len__(self) -> int: ...
    def array(self, columns: Optional[Sequence[str]] = None) -> npt.NDArray[np.float64]: ...

class RunResult:
    """What `run` returns: tracks, poses (None without keypoints), summary."""

    tracks: Table
    poses: Optional[Table]
    summary: Dict[str, Any]

def run(
    config: PathLike,
    set: Optional[Overrides] = None,
    *,
    outputs: bool = True,
) -> RunResult: ...

class Tracker:
    """The tracker, stepped frame by frame with detections as numpy arrays."""

    def __init__(
        self, cameras: PathLike, params: Optional[Mapping[str, Any]] = None
    ) -> None: ...
    @staticmethod
    def from_config(config: PathLike, set: Optional[Overrides] = None) -> "Tracker": ...
    @property
    def camera_names(self) -> list[str]: ...
    @property
    def keypoint_count(self) -> int: ...
    def step(
        self,
        frame: int,
        detections: Mapping[str, Optional[ArrayLike]],
        keypoints: Optional[Mapping[str, Optional[ArrayLike]]] = None,
        embeddings: Optional[Mapping[str, Optional[ArrayLike]]] = None,
    ) -> npt.NDArray[np.float64]:
        """Returns the frame's estimates, an (M, 7) array
        `id, x, y, z, half_x, half_y, half_z`, sorted by id."""
    @property
    def poses(self) -> npt.NDArray[np.float64]:
        """(M, K, 4) `x, y, z, observed` of the last step's estimates."""
    @property
    def motion(self) -> npt.NDArray[np.float64]:
        """(M, 6) `vx, vy, vz, std_x, std_y, std_z` of the last step's estimates."""
    @property
    def tracker_seconds(self) -> float:
        """Seconds in the tracker's step so far, as `track run` times its
        `tracker_seconds` (the step alone, not the arrays' conversion)."""
    @property
    def stats(self) -> Dict[str, Any]: ...
    @property
    def health(self) -> list[Dict[str, Any]]: ...

def evaluate(
    gt: Union[PathLike, Table, Mapping[str, ArrayLike], ArrayLike],
    tracks: Union[PathLike, Table, Mapping[str, ArrayLike], ArrayLike],
    distance: str = "giou",
    threshold: Optional[float] = None,
) -> Dict[str, Any]: ...

def evaluate_poses(
    gt: Union[PathLike, Table, Mapping[str, ArrayLike], ArrayLike],
    poses: Union[PathLike, Table, Mapping[str, ArrayLike], ArrayLike],
    protocol: str = "shelf",
    joints: Optional[str] = None,
    match_mm: float = 500.0,
    pck_mm: float = 150.0,
) -> Dict[str, Any]: ...
