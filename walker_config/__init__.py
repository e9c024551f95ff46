"""Configuration: the parameter-spec framework (:mod:`walker_config.spec`) and where the installed
params/ files are (:mod:`walker_config.data`). Imports only the standard library."""

from .data import DEFAULT_PARAMS, PACKAGE, can_config, params_dir, params_file
from .spec import ParamError, from_mapping, load_yaml, param_specs, spec, unwrap_ros_params

__all__ = ["DEFAULT_PARAMS", "PACKAGE", "ParamError", "can_config", "from_mapping", "load_yaml",
           "param_specs", "params_dir", "params_file", "spec", "unwrap_ros_params"]
