"""stride_mujoco: the MuJoCo bridge of stride (wire format, conventions, simulation, zenoh loops)."""

__version__ = "0.1.0"
