"""Attitude and position sensors (seed section 8): discrete-time symbolic models with failure injection."""

from adcs_opt.models.sensors.base import Sensor, SensorSample
from adcs_opt.models.sensors.encoder import GimbalEncoder
from adcs_opt.models.sensors.failures import FAILURE_MODES, FailureConfig, SensorParameterError
from adcs_opt.models.sensors.gps import GPS
from adcs_opt.models.sensors.gyro import Gyro
from adcs_opt.models.sensors.magnetometer import Magnetometer
from adcs_opt.models.sensors.nadir import NadirSensor
from adcs_opt.models.sensors.star_tracker import StarTracker
from adcs_opt.models.sensors.sun_sensors import CoarseSunSensors, FineSunSensor
from adcs_opt.models.sensors.tachometer import WheelTachometer

__all__ = [
    "GimbalEncoder",
    "FAILURE_MODES",
    "GPS",
    "CoarseSunSensors",
    "FailureConfig",
    "FineSunSensor",
    "Gyro",
    "Magnetometer",
    "NadirSensor",
    "Sensor",
    "SensorParameterError",
    "SensorSample",
    "StarTracker",
    "WheelTachometer",
]
