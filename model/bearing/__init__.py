"""Bearing physics: geometry, kinematics, Hertz contact and the Patil (2010) simulator.

Modules
-------
geometry
    ``BearingGeometry``: ball set, contact angle, clearance, groove conformities and
    elastic constants, validated field by field.
catalogue
    ``CATALOGUE`` of sourced geometries (the paper's 6305, the CWRU 6205/6203, ...) and
    ``get_bearing``.
kinematics
    Fault frequencies FTF, BPFO, BPFI, BSF (and 2 x BSF) in Hz or in shaft orders.
rating
    ``static_load_rating_n``: the ISO 76 basic static load rating C_0.
contact
    Harris' load-deflection factor K from the elliptic integrals, the Hertz ball forces,
    the static load distribution and the radial stiffness.
dynamics
    The 2-DOF equations of motion with the half-sine defect, as a numpy right-hand side
    and as the compiled fixed-step RK4 kernel, batched over parameter sets.
simulate
    ``Defect``, ``SimulationCase``, ``SimulationResult``; ``simulate_response`` and
    ``simulate_batch`` (the driver: step size, equilibrium start, transient removal),
    and ``summarize_simulation`` (the figures the CLI prints).
"""

from model.bearing.catalogue import CATALOGUE, get_bearing
from model.bearing.contact import (
    LoadDistribution,
    RaceContact,
    ball_contact_forces,
    contact_ellipticity,
    dimensionless_deformation,
    harris_load_deflection_factor,
    load_deflection_factor,
    race_contact,
    radial_stiffness,
    series_load_deflection_factor,
    static_load_distribution,
)
from model.bearing.dynamics import (
    DynamicsParameters,
    ball_angles,
    defect_gap,
    equations_of_motion,
    integrate_batch,
)
from model.bearing.geometry import BearingGeometry
from model.bearing.kinematics import FaultFrequencies, fault_frequencies, fault_orders
from model.bearing.rating import static_load_rating_n
from model.bearing.simulate import (
    Defect,
    SimulationCase,
    SimulationResult,
    dynamics_parameters,
    effective_defect_depth,
    line_amplitude,
    simulate_batch,
    simulate_response,
    summarize_simulation,
)

__all__ = [
    "CATALOGUE",
    "BearingGeometry",
    "Defect",
    "DynamicsParameters",
    "FaultFrequencies",
    "LoadDistribution",
    "RaceContact",
    "SimulationCase",
    "SimulationResult",
    "ball_angles",
    "ball_contact_forces",
    "contact_ellipticity",
    "defect_gap",
    "dimensionless_deformation",
    "dynamics_parameters",
    "effective_defect_depth",
    "equations_of_motion",
    "fault_frequencies",
    "fault_orders",
    "get_bearing",
    "harris_load_deflection_factor",
    "integrate_batch",
    "line_amplitude",
    "load_deflection_factor",
    "race_contact",
    "radial_stiffness",
    "series_load_deflection_factor",
    "simulate_batch",
    "simulate_response",
    "static_load_distribution",
    "static_load_rating_n",
    "summarize_simulation",
]
