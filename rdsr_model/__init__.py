# Copyright 2026 rdsr_model developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
GVS statics of rod-driven soft continuum robots: the flat public API.

    from rdsr_model import config_path, load_description, RobotModel, Scene, StaticsProblem
    from rdsr_model import StaticsSolver
    model = RobotModel(load_description(config_path('rdsr_two_module.yaml')))
    solver = StaticsSolver(StaticsProblem(model, Scene(gravity=[9.81, 0, 0])))
    result = solver.solve([0.150, 0.160, 0.180, 0.310, 0.310, 0.340]).require()

The names live in the layer packages (``maths``, ``gvs``, ``inverse``, ``cores``, ``offline``,
``batch``, and ``cli`` for the batch run with the CLI's commands) and are loaded on first use,
so ``import rdsr_model`` stays cheap and pulls in no optional package.
"""

import importlib

# Public name -> the module that defines it.
_API = {
    'config_path': 'resources',
    'ConfigError': 'gvs.yaml_config',
    'RobotDescription': 'gvs.description',
    'load_description': 'gvs.description',
    'RobotModel': 'gvs.model',
    'PointWrench': 'gvs.scene',
    'Scene': 'gvs.scene',
    'StaticsProblem': 'gvs.statics',
    'SolverOptions': 'gvs.solver',
    'StaticResult': 'gvs.solver',
    'StaticsSolver': 'gvs.solver',
    'ShapeSampler': 'gvs.sampling',
    'sensor_lengths': 'gvs.sampling',
    'sensor_strains': 'gvs.sampling',
    'StrainSet': 'gvs.strain_presets',
    'PAPER': 'gvs.strain_presets',
    'FULL': 'gvs.strain_presets',
    'LADDER': 'gvs.strain_presets',
    'ladder_of': 'gvs.strain_presets',
    'StrainSelector': 'gvs.strain_selection',
    'Selection': 'gvs.strain_selection',
    'TipLoadEstimator': 'inverse.tip_load',
    'EstimatorOptions': 'inverse.tip_load',
    'TipLoadEstimate': 'inverse.tip_load',
    'ContactEstimator': 'inverse.contact',
    'ContactEstimate': 'inverse.contact',
    'Identification': 'inverse.identification',
    'IdentificationOptions': 'inverse.identification',
    'Observation': 'inverse.identification',
    'Fit': 'inverse.identification',
    'resolve_parameter': 'inverse.identification',
    'InverseStatics': 'inverse.statics',
    'InverseOptions': 'inverse.statics',
    'InverseResult': 'inverse.statics',
    'TipController': 'inverse.control',
    'ControllerOptions': 'inverse.control',
    'Trajectory': 'inverse.control',
    'SimulatedRobot': 'gvs.simulated_robot',
    'ActuatorOptions': 'gvs.simulated_robot',
    'arc_rod_lengths': 'gvs.configurations',
    'random_arcs': 'gvs.configurations',
    'MessageFactory': 'cores.messages',
    'ModelCore': 'cores.model_core',
    'SensorCore': 'cores.sensor_core',
    'EstimatorCore': 'cores.estimator_core',
    'InverseCore': 'cores.inverse_core',
    'SimCore': 'cores.sim_core',
    'ControllerCore': 'cores.controller_core',
    'BagError': 'offline.bag_io',
    'replay': 'offline.replay',
    'SessionOptions': 'offline.session',
    'simulate_session': 'offline.session',
    'ClosedLoop': 'offline.closed_loop',
    'LoopOptions': 'offline.closed_loop',
    'calibrate': 'offline.calibration_fit',
    'write_report': 'offline.report',
    'read_session': 'offline.identification',
    'read_table': 'offline.identification',
    'write_overlay': 'offline.identification',
    'load_plan': 'batch.plan',              # the batch layer; Dask only when a batch runs
    'PlanError': 'batch.plan',
    'run_batch': 'cli.commands',           # the batch run with the CLI's commands as its steps
    'SchedulerError': 'batch.run',
    'run_job': 'cli.commands',
}
__all__ = sorted(_API)


def __getattr__(name: str):
    """Load a public name from its layer on first use (PEP 562); ``__version__`` too."""
    if name == '__version__':
        from .resources import package_version
        return package_version()
    if name not in _API:
        raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
    value = getattr(importlib.import_module(f'.{_API[name]}', __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public API with the module's own names."""
    return sorted(list(globals()) + __all__)
