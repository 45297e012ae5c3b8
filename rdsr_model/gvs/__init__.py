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
The GVS layer: the model and its statics.

The robot description, the model, elasticity, actuation, kinematics, scenes, the residual and
Jacobian, the solver, its stability and validity checks, the strain presets and their selection,
and what is sampled from a solution. Compiled kernels sit beside the code they accelerate
(``*_numba.py``). The problems built on this model live in ``inverse``. Imports only ``maths``.
"""
