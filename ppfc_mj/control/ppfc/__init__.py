"""The paper's PPF / NDO / RBFNN formation controller (``controller.kind: ppfc``).

:mod:`.controller` is the readable numpy version; :mod:`.compiled` its compiled step, which
calls the same laws (:mod:`ppfc_mj.control.laws`) on scalars.
"""

from ppfc_mj.control.ppfc.controller import PPFController, Telemetry
from ppfc_mj.control.ppfc.params import NetworkParams, PPFCGains

__all__ = ["PPFController", "PPFCGains", "NetworkParams", "Telemetry"]
