"""Control: the paper's laws, the controllers built from them, the mixer (pure numpy).

Imports neither MuJoCo nor the scenario schema (a test checks it): controllers are built from
parameter records (:class:`~ppfc_mj.control.base.ControllerContext` and each controller's own),
never from a scenario file.
"""
