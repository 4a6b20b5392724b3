"""The world: the composed MuJoCo scene, the plant that reads and drives it, the truth effects
the controller never sees, and the drones' sensors. Import the modules you need; this package
loads nothing on its own (``world.platform`` and ``world.state`` need no MuJoCo).
"""
