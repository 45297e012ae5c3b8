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
The inverse layer: problems solved on the forward model, not part of it.

Tip-load estimation from the sensor lengths, with each module's modulus (``tip_load``), and of
one point contact's place and force along the body (``contact``); inverse statics, the rod
lengths that put the tip at a target (``statics``); and identification of material parameters
from recorded data (``identification``). Each solves the forward statics of ``gvs`` inside its own
iteration and reuses its factorisations and compiled kernels. Imports ``maths`` and ``gvs``.
"""
