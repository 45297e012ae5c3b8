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
The fast-math flags of the compiled kernels (LLVM's), spelled out: one place for them.

No ``reassoc``: with it (numba's ``fastmath=True`` has it) LLVM may reorder sums differently
for each specialisation and compile context of a kernel, and the code numba cached was not the
code it had run: the load Jacobian loaded from the cache differed, in its last bits, from the
one compiled in the process that wrote the cache, so an answer depended on which process had
compiled the kernels (a batch job on a fresh machine against the same command run by hand).
No ``nnan`` or ``ninf`` either: the solves must see a non-finite residual. Against the same
flags with ``reassoc`` (A/B, one session, two runs each): the same on the paper's strains
(residual 13.1 us, Jacobian 58 us, warm solve 85 against 84 us), about 5 % on the richer ones
(44 DOF: residual 20.5 against 19.1 us, warm solve 180 against 171 us). ``test_statics_numba``
compares a fresh compile with a cache load.
"""

FASTMATH = {'nsz', 'arcp', 'contract', 'afn'}
