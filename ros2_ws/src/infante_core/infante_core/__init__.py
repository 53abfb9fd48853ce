"""infante_core: the types and maths the pure cores share, with no ROS dependency.

:mod:`.errors` (the project's error base, ``InfanteError``), :mod:`.samples` (typed core
samples: odometry, depth, fin command), :mod:`.frames` (NED/FRD <-> ENU/FLU, the one place),
:mod:`.stamps` (stamp gates and refusal logs), :mod:`.ranges` (one range per physical
quantity). ``pip install ros2_ws/src/infante_core`` gives them without ROS; the simulator's and
the controllers' pure cores import only these (tests/test_architecture.py checks it).
"""
