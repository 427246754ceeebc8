"""The simulated arm: MuJoCo, actuators with lag and limits, friction, torque sensors."""
