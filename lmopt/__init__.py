"""lmopt: Location Matrix optimisation of passive suspension networks.

The package is split one module per concept:

* :mod:`lmopt.io.matrices`      exported mass, damping, stiffness and input matrices
* :mod:`lmopt.model.location`    location matrices Lm = U U^T
* :mod:`lmopt.devices.networks`    series-parallel networks and their admittances
* :mod:`lmopt.devices.passivity`   positive-real (passivity) certificates
* :mod:`lmopt.dynamics.statespace`  the Location Matrix state space
* :mod:`lmopt.dynamics.responses`   frequency and time responses
* :mod:`lmopt.config.load`      validated YAML configuration
* :mod:`lmopt.model.setup`      the jobs the command line runs
"""

__version__ = "0.1.0"
