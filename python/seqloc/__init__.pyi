# Type stubs of the seqloc package (the pybind11 module seqloc._seqloc and __init__.py).
import os
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
_Path = Union[str, os.PathLike]

class Error(RuntimeError): ...

class DescriptorSettings:
    method: str
    channels: List[str]
    ldb_bits: str
    ldb_selection_bits: List[int]
    thumbnail_width: int
    thumbnail_height: int
    thumbnail_patch: int
    thumbnail_unit_norm: bool
    group: int
    def __init__(self) -> None: ...

class SearchSettings:
    non_match_cost: float
    speeds: List[str]
    speed_change_cost: float
    speed_entry_cost: float
    step_min: int
    step_max: int
    transition_penalty: float
    sigma: float
    normalisation: str
    normalisation_window: int
    contrast_floor: float
    contrast_leave_one_out: bool
    standout_entry: bool
    background_frames: int
    distinct_radius: int
    margin_window: int
    off_map_margin: float
    confidence_center: float
    confidence_slope: float
    decay: float
    expansion_rate: float
    max_nodes: int
    hypothesis_radius: int
    switch_cost: float
    lost_window: int
    lost_fraction: float
    relocalization_candidates: int
    relocalization_cost: float
    relocalization_interval: int
    relocalization_confidence: float
    relocalization_trace: int
    max_lag: int
    def __init__(self) -> None: ...

class Config:
    descriptor: DescriptorSettings
    search: SearchSettings
    float_metric: str
    candidate_index: str
    correspondence_radius_m: float
    def __init__(self) -> None: ...
    def check(self) -> None: ...

def load_config(path: str) -> Config: ...

class Drive:
    name: str
    path: str
    condition: str
    poses: str
    video_step: int
    def __init__(self, name: str, path: str, condition: str = "", poses: str = "",
                 video_step: int = 1) -> None: ...

class Map:
    @staticmethod
    def load(path: str, verify_checksums: bool = True) -> Map: ...
    @staticmethod
    def build(config: Config,
              drives: Union[Mapping[str, _Path], Iterable[Union[Tuple[str, _Path], Drive]], Drive],
              correspondences: str = "positions", skip_unreadable: bool = False) -> Map: ...
    @staticmethod
    def from_arrays(sequences: Union[Mapping[str, npt.ArrayLike], Iterable[Tuple[str, npt.ArrayLike]]],
                    positions: Optional[Mapping[str, npt.ArrayLike]] = None, bits: int = 0,
                    correspondences: str = "positions", radius: float = 25.0,
                    conditions: Optional[Mapping[str, str]] = None) -> Map: ...
    def save(self, path: str, replace: bool = False) -> None: ...
    @property
    def sequence_names(self) -> List[str]: ...
    @property
    def sequence_sizes(self) -> List[int]: ...
    @property
    def frame_count(self) -> int: ...
    @property
    def correspondence_count(self) -> int: ...
    @property
    def descriptor_kind(self) -> str: ...
    @property
    def descriptor_dims(self) -> int: ...
    @property
    def descriptor_summary(self) -> str: ...
    @property
    def external_descriptors(self) -> bool: ...
    def __len__(self) -> int: ...
    def descriptors(self, sequence: int) -> np.ndarray: ...
    def position(self, sequence: int, frame: int) -> Optional[Tuple[float, float]]: ...

class Answer:
    @property
    def query(self) -> int: ...
    @property
    def state(self) -> str: ...
    @property
    def matched(self) -> bool: ...
    @property
    def sequence(self) -> Optional[str]: ...
    @property
    def frame(self) -> Optional[int]: ...
    @property
    def cost(self) -> float: ...
    @property
    def confidence(self) -> Optional[float]: ...
    @property
    def position(self) -> Optional[Tuple[float, float]]: ...
    @property
    def lost(self) -> bool: ...
    @property
    def relocalized(self) -> bool: ...
    @property
    def evaluations(self) -> int: ...

class Localizer:
    def __init__(self, map: Map, config: Optional[Config] = None) -> None: ...
    def localize(self, query: Union[np.ndarray, _Path]) -> Answer: ...
    def localize_code(self, code: np.ndarray) -> Answer: ...
    def localize_file(self, path: str) -> Answer: ...
    def take_final_path(self) -> List[Answer]: ...
    def finish(self) -> List[Answer]: ...
    def reset(self) -> None: ...
    @property
    def queries(self) -> int: ...
    @property
    def config(self) -> Config: ...
    @property
    def map(self) -> Map: ...

def evaluate(map: Map, queries: Union[_Path, np.ndarray], config: Optional[Config] = None,
             gt: str = "align:1", methods: Sequence[str] = ("graph",), gt_sequence: str = "",
             gt_radius: float = 25.0, gt_places: bool = False, sweep: bool = True,
             sweep_points: int = 15) -> Dict[str, Any]: ...

def evaluation_methods() -> Dict[str, Dict[str, Any]]: ...

def read_results(path: _Path) -> Dict[str, Any]: ...
