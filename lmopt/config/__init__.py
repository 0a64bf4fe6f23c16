"""The YAML configuration: read, validate, resolve paths. Nothing is loaded here.

Every key is checked: an unknown key is rejected naming it and the nearest
valid key; a wrong type or value names the file, the key path (e.g.
``optimisation.global.max_evaluations``) and what was expected. Relative
paths resolve from the folder of the config file. The result is a tree of
frozen dataclasses (:mod:`lmopt.config.schema`) that :mod:`lmopt.model.setup`
turns into models, locations and networks.

Modules: :mod:`~lmopt.config.yaml` (reading YAML), :mod:`~lmopt.config.context`
(the validation toolkit), :mod:`~lmopt.config.schema` (the dataclasses of the sections),
:mod:`~lmopt.config.load` (:class:`Config`, the top level, model, location, outputs, track,
curving), :mod:`~lmopt.config.optimisation` (stages, costs, constraints),
:mod:`~lmopt.config.cost_keys` (the keys of each registered cost type).
"""

from lmopt.config.cost_keys import CostKeys, cost_keys, cost_type_names, register_cost_keys
from lmopt.config.load import Config, load_config, shipped_networks_dir
from lmopt.config.schema import (
    AGGREGATES,
    DEFAULT_GLOBAL,
    DEFAULT_LOCAL,
    GLOBAL_ALGORITHMS,
    LOCAL_ALGORITHMS,
    SPECTRA,
    BaselineConfig,
    ConstraintConfig,
    CostConfig,
    CurvingConfig,
    ElementOverrides,
    LocationConfig,
    MatrixSource,
    ModelConfig,
    NetworkRef,
    OperatingPointConfig,
    OptimisationConfig,
    OutputConfig,
    StabilityConfig,
    StageConfig,
    TrackConfig,
)
from lmopt.config.yaml import read_yaml

__all__ = [
    "AGGREGATES",
    "DEFAULT_GLOBAL",
    "DEFAULT_LOCAL",
    "GLOBAL_ALGORITHMS",
    "LOCAL_ALGORITHMS",
    "SPECTRA",
    "BaselineConfig",
    "Config",
    "ConstraintConfig",
    "CostConfig",
    "CostKeys",
    "CurvingConfig",
    "ElementOverrides",
    "LocationConfig",
    "MatrixSource",
    "ModelConfig",
    "NetworkRef",
    "OperatingPointConfig",
    "OptimisationConfig",
    "OutputConfig",
    "StabilityConfig",
    "StageConfig",
    "TrackConfig",
    "cost_keys",
    "cost_type_names",
    "load_config",
    "read_yaml",
    "register_cost_keys",
    "shipped_networks_dir",
]
