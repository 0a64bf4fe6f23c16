"""lmopt: Location Matrix optimisation of passive suspension networks.

Finds the best passive suspension network (springs, dampers, inerters) and its
element values inside a large linear vehicle model (Lewis et al., ISMA 2018)::

    import lmopt
    cfg = lmopt.load_config("configs/two_mass.yaml")   # or lmopt.Config.from_dict({...})
    res = lmopt.optimise(cfg, output_dir="results", jobs=2)
    res.ranking()                                       # the records `lmopt compare` prints
    lmopt.read_results("results/two_mass.h5")
    lmopt.evaluate(cfg, "L4", {"c_s": 4e4})             # one design: cost terms, poles
    lmopt.run_nonlinear_check("results/vehicle_primary.h5")  # the best designs, nonlinear contact
    lmopt.Network.from_expression("k || (c -- b)")
    lmopt.enumerate_networks(4, {"inerter": 2}, "k_y")  # every network of up to 4 elements

Packages, by concept (imports flow downwards; the numerics import nothing above them):

* :mod:`lmopt.cli`       one thin module per command
* :mod:`lmopt.optimisation`  cost terms, the evaluator, algorithms, search, Pareto, the run
* :mod:`lmopt.config`    the YAML schema, loading and path resolution
* :mod:`lmopt.io`        matrix files (.mat, .npz, .csv), tables, network files, results HDF5
* :mod:`lmopt.model`     the exported model, the prepared setup, the speed fit
* :mod:`lmopt.railway`   track spectra, comfort weighting, curving, critical speed, vehicle
* :mod:`lmopt.dynamics`  location matrices, state space, frequency and stability engines,
                         time responses
* :mod:`lmopt.devices`   networks and their grammar, admittances, passivity
* :mod:`lmopt.examples`  example writers and scalable test models
"""

from lmopt._version import __version__
from lmopt.api import DesignEvaluation, OptimisationResult, check, evaluate, optimise
from lmopt.config import Config, load_config
from lmopt.devices.admittance import Admittance
from lmopt.devices.enumeration import enumerate_networks
from lmopt.devices.networks import Network
from lmopt.errors import InputError
from lmopt.io.results import ResultsFile, read_results
from lmopt.optimisation.nonlinear_run import NonlinearRun, run_nonlinear_check
from lmopt.optimisation.ranking import rank_records
from lmopt.optimisation.ranking_format import format_ranking

__all__ = [
    "Admittance",
    "Config",
    "DesignEvaluation",
    "InputError",
    "Network",
    "NonlinearRun",
    "OptimisationResult",
    "ResultsFile",
    "__version__",
    "check",
    "enumerate_networks",
    "evaluate",
    "format_ranking",
    "load_config",
    "optimise",
    "rank_records",
    "read_results",
    "run_nonlinear_check",
]
