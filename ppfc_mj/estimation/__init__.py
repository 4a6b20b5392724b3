"""State estimation between the sensors and the controllers (``estimator`` in a scenario).

:mod:`.laws` holds the equations (one copy, laws of :mod:`ppfc_mj.lawkit`), :mod:`.filters` the
estimators that apply them to the readings of :mod:`ppfc_mj.world.imu`. The estimator sees only
sensor outputs; the loop is read state -> sensors -> estimator -> controller -> filter -> mixer.
"""

__all__: list[str] = []
