"""The paper's control laws, one small elementwise function each (see :mod:`ppfc_mj.lawkit`).

Every function here is applied by numpy to ``(n, 3)`` arrays in the readable controller and
compiled by numba on scalars in the compiled step: one copy of each law. The stateful parts
(observer, networks, command filter) are small classes next to their laws.
"""
