"""Admittance control and the force-torque signal path."""

from mm_phri_env.control.admittance import AdmittanceController, AdmittanceParams
from mm_phri_env.control.ft_sensor import ForceTorqueSensor

__all__ = ["AdmittanceController", "AdmittanceParams", "ForceTorqueSensor"]
