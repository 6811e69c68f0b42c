"""The scenario: a strict, validated description of one simulation run.

A :class:`Scenario` composes four independent parts (``shared/DESIGN.md``):

* **model options**: :class:`WheelRailSettings` (profiles, contact laws, material);
* **parameter sets**: :class:`VehicleSpec` and :class:`TrackSpec`, each a named preset
  (data files in ``solver/data/presets``, named after their source, with citations;
  see :mod:`solver.scenario.presets`) or inline parameters, plus ``overrides``;
* **the run**: :class:`LineSpec`, the ``irregularities`` list and :class:`RunSettings`;
* **solver settings**: :class:`SolverSettings`.

Units are SI everywhere (m, s, kg, N, rad) except in fields whose name says otherwise
(``speed_kmh``, ``amplitude_mm``). Every model forbids unknown keys; a misspelt key is
reported with a "did you mean ..." hint built with :mod:`difflib` from the model's field
names. Cross-field checks (a curvature or cant jump without a transition, an irregularity
band longer than the track window, exactly one of distance/duration, ...) report the
field path and the limit. The stability of ``dt`` is checked by the engine, not here.

Relative paths (profile files, measured irregularity files) are resolved against the
folder given as ``base_dir`` in the validation context; :func:`solver.scenario.load_scenario`
passes the scenario file's folder. The stored value is the resolved absolute path, so a
scenario dumped with ``model_dump`` and loaded again is equal to the original.
"""

from __future__ import annotations

import difflib
import math
import re
import typing
from fractions import Fraction
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Optional, Union

from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    NonNegativeFloat,
    PositiveFloat,
    PositiveInt,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    field_validator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from solver.line import GRAVITY, Curve, Line, Tangent, Transition

__all__ = [
    "StrictModel",
    "YawDamper",
    "SecondaryLateralDamper",
    "VerticalDamper",
    "LateralBumpStop",
    "PassengerVehicleParameters",
    "WedgeDamper",
    "AxleBoxAdapter",
    "CentrePlate",
    "SideBearer",
    "FreightVehicleParameters",
    "VehicleParameters",
    "BallastedTrackParameters",
    "VehicleSpec",
    "TrackSpec",
    "WheelRailSettings",
    "LineSection",
    "LineSpec",
    "CosineIrregularity",
    "RandomIrregularity",
    "FileIrregularity",
    "Irregularity",
    "RunSettings",
    "SolverSettings",
    "Scenario",
    "override_names",
    "apply_overrides",
    "parse_slope",
    "did_you_mean",
]


# ------------------------------------------------------------------------------ helpers

def did_you_mean(word: str, choices, *, cutoff: float = 0.6) -> str:
    """A ``"; did you mean 'x'?"`` suffix for ``word`` among ``choices`` ("" if none is close).

    Parameters
    ----------
    word : str
        The unknown name.
    choices : iterable of str
        The allowed names.
    cutoff : float
        :func:`difflib.get_close_matches` similarity cutoff in [0, 1].
    """
    choices = [str(c) for c in choices]
    close = difflib.get_close_matches(str(word), choices, n=3, cutoff=cutoff)
    if not close:
        # Case and separator slips ("Speed_KMH", "speed-kmh") are not "close" to difflib.
        folded = {re.sub(r"[\s\-]+", "_", c.lower()): c for c in choices}
        key = re.sub(r"[\s\-]+", "_", str(word).lower())
        close = [folded[k] for k in difflib.get_close_matches(key, list(folded), n=3, cutoff=cutoff)]
    if not close:
        return ""
    return "; did you mean " + " or ".join(repr(c) for c in close) + "?"


def _problems(title: str, problems: list[tuple[tuple, str, Any]]):
    """Raise one ValidationError holding several located problems.

    Raised inside a validator, pydantic prefixes each ``loc`` with the location of the
    model being validated, so ``("sections",)`` raised by :class:`LineSpec` is reported
    as ``line.sections``.
    """
    raise ValidationError.from_exception_data(
        title,
        [{"type": PydanticCustomError("scenario_check", msg), "loc": tuple(loc), "input": inp}
         for loc, msg, inp in problems],
    )


def _reissue(err: dict) -> dict:
    """A pydantic error dict turned back into init-details, keeping its message."""
    return {"type": PydanticCustomError(err["type"], err["msg"]), "loc": err["loc"], "input": err.get("input")}


_NUMBER_FIELDS: dict = {}  # model class -> (its number fields, its number-vector fields)


class StrictModel(BaseModel):
    """Base of every scenario model: unknown keys are errors with a "did you mean" hint.

    NaN and infinite floats are rejected (``allow_inf_nan=False``).
    """

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @model_validator(mode="before")
    @classmethod
    def _no_bools_for_numbers(cls, data):
        # pydantic takes true/false for a float or an int (as 1/0): `speed_kmh = true`
        # or --set run.speed_kmh=true ran at 1 km/h.
        if not isinstance(data, dict):
            return data
        numbers = _NUMBER_FIELDS.get(cls)
        if numbers is None:
            kinds = {name: _strip_optional(info.annotation) for name, info in cls.model_fields.items()}
            numbers = _NUMBER_FIELDS[cls] = ({n for n, a in kinds.items() if _is_number(a)},
                                             {n for n, a in kinds.items() if _is_vector(a)})
        problems = []
        for name, value in data.items():
            if isinstance(value, bool) and name in numbers[0]:
                problems.append(((name,), f"expected a number, got {str(value).lower()}", value))
            elif isinstance(value, list) and name in numbers[1]:
                problems += [((name, i), f"expected a number, got {str(v).lower()}", v)
                             for i, v in enumerate(value) if isinstance(v, bool)]
        if problems:
            _problems(cls.__name__, problems)
        return data

    @model_validator(mode="wrap")
    @classmethod
    def _hint_unknown_keys(cls, data, handler):
        # extra="forbid" reports "Extra inputs are not permitted" at loc (key,); the
        # hint needs this model's field names, which are only known here.
        try:
            return handler(data)
        except ValidationError as exc:
            errors = exc.errors()
            if not any(e["type"] == "extra_forbidden" and len(e["loc"]) == 1 for e in errors):
                raise
            allowed = list(cls.model_fields)
            issued = []
            for e in errors:
                if e["type"] == "extra_forbidden" and len(e["loc"]) == 1:
                    key = str(e["loc"][0])
                    hint = did_you_mean(key, allowed)
                    if not hint:
                        hint = _other_section(key, cls) + "; allowed: " + ", ".join(allowed)
                    issued.append({"type": PydanticCustomError("extra_forbidden", f"unknown field {key!r}{hint}"),
                                   "loc": e["loc"], "input": e.get("input")})
                else:
                    issued.append(_reissue(e))
            raise ValidationError.from_exception_data(exc.title, issued) from None


def _other_section(key: str, cls) -> str:
    """``"; it belongs in [solver] (solver.dt)"`` when ``key`` is a field of another section
    of the scenario than ``cls`` (a TOML key written under the wrong table header), else ""."""
    sections = {"run": RunSettings, "solver": SolverSettings, "wheel_rail": WheelRailSettings, "line": LineSpec}
    for name, section in sections.items():
        if section is not cls and key in section.model_fields:
            return f"; it belongs in [{name}] ({name}.{key})"
    return ""


def parse_slope(value) -> float:
    """A rail inclination given as ``"1/40"``, ``"1:40"``, ``"0.025"`` or a number -> float slope.

    Parameters
    ----------
    value : str or float
        Slope (tan of the inclination angle) [-].

    Returns
    -------
    float
        The slope, e.g. 0.025 for 1:40.
    """
    if isinstance(value, bool):
        raise ValueError(f"rail cant must be a slope such as '1/40' or 0.025, got {value!r}")
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, str):
        text = value.strip().replace(":", "/")
        try:
            return float(Fraction(text))
        except (ValueError, ZeroDivisionError):
            pass
    raise ValueError(f"rail cant must be a slope such as '1/40', '1:40' or 0.025, got {value!r}")


Slope = Annotated[
    float,
    BeforeValidator(parse_slope),
    WithJsonSchema({"anyOf": [{"type": "number"},
                              {"type": "string", "pattern": r"^\s*[0-9.]+\s*([/:]\s*[0-9.]+)?\s*$"}],
                    "description": "Rail inclination as a slope: '1/40', '1:40' or 0.025 (stored as a float)."}),
]

#: Three positive components (x, y, z) [unit of the field].
Vector3 = Annotated[list[PositiveFloat], Field(min_length=3, max_length=3)]
#: Three non-negative components (x, y, z).
Vector3NonNegative = Annotated[list[NonNegativeFloat], Field(min_length=3, max_length=3)]
#: A force-velocity point ``[v, F]``: relative velocity [m/s] and force [N].
ForceVelocityPoint = Annotated[list[NonNegativeFloat], Field(min_length=2, max_length=2)]


def _check_force_velocity(points: list[list[float]]) -> list[list[float]]:
    for i in range(1, len(points)):
        (v0, f0), (v1, f1) = points[i - 1], points[i]
        if not v1 > v0:
            raise ValueError(f"force_velocity velocities must increase strictly: point {i} has "
                             f"v = {v1!r} m/s after {v0!r} m/s")
        if f1 < f0:
            raise ValueError(f"force_velocity forces must not decrease: point {i} has "
                             f"F = {f1!r} N after {f0!r} N")
    return points


_FV_DESCRIPTION = (
    "Force-velocity characteristic: points [v (m/s), F (N)] at v >= 0, v strictly increasing, "
    "F non-decreasing. The point (0, 0) is implied if absent, the characteristic is odd "
    "(F(-v) = -F(v)), linear between points and constant beyond the last one.")


#: Rolling radii of railway wheels [m]: from the 330 mm diameter wheels of low-floor
#: wagons to 1.6 m diameter, above the largest bogie-vehicle wheel (1250 mm locomotive
#: wheels, EN 13262's range). Outside it a value is an input slip: mm for m, or the
#: diameter given for the radius. ``vtcd geometry --r0`` takes the same range.
WHEEL_RADIUS_RANGE = (0.15, 0.8)


def _check_wheel_radius(value: float) -> float:
    lo, hi = WHEEL_RADIUS_RANGE
    if not lo <= value <= hi:
        raise ValueError(f"wheel radius {value!r} m is outside {lo:g}-{hi:g} m (wheel diameters "
                         f"{2e3 * lo:.0f}-{2e3 * hi:.0f} mm): a radius in metres, not a diameter or mm")
    return value


#: A wheel's rolling radius [m], within :data:`WHEEL_RADIUS_RANGE`.
WheelRadius = Annotated[PositiveFloat, AfterValidator(_check_wheel_radius)]


# ------------------------------------------------------------------------------ vehicle

class YawDamper(StrictModel):
    """Anti-yaw damper between bogie frame and carbody, one on each side of each bogie.

    Modelled as a nonlinear damper in series with a spring (Maxwell element).
    """

    semi_span: PositiveFloat = Field(description="Lateral distance from the track centreline to each damper [m].")
    series_stiffness: PositiveFloat = Field(description="Stiffness in series with the damper (joints, rubber) [N/m].")
    force_velocity: list[ForceVelocityPoint] = Field(min_length=1, description=_FV_DESCRIPTION)

    @field_validator("force_velocity")
    @classmethod
    def _increasing(cls, value):
        return _check_force_velocity(value)


class SecondaryLateralDamper(StrictModel):
    """Secondary lateral damper (bogie frame to carbody), one per bogie, with series stiffness."""

    series_stiffness: PositiveFloat = Field(description="Stiffness in series with the damper [N/m].")
    force_velocity: list[ForceVelocityPoint] = Field(min_length=1, description=_FV_DESCRIPTION)

    @field_validator("force_velocity")
    @classmethod
    def _increasing(cls, value):
        return _check_force_velocity(value)


class VerticalDamper(StrictModel):
    """A linear vertical damper, one on each side (of each axle box, or of each bogie)."""

    damping: PositiveFloat = Field(description="Damping coefficient of one damper [N s/m].")
    semi_span: PositiveFloat = Field(description="Lateral distance from the track centreline to each damper [m].")


class LateralBumpStop(StrictModel):
    """Secondary lateral bump stop (bogie frame to carbody), one per bogie.

    Not given by any preset's source; when a vehicle has ``lateral_bump_stop = None`` no
    bump stop is modelled. The defaults (40 mm free play, 1 MN/m) are generic values of
    this project, not of a source.
    """

    clearance: PositiveFloat = Field(0.04, description="Free lateral play before contact [m].")
    stiffness: PositiveFloat = Field(1.0e6, description="Contact stiffness beyond the clearance [N/m].")


class _VehicleRecord(StrictModel):
    """What every vehicle parameter set carries besides its physics: a preset must fill
    ``title``, ``source`` and ``notes`` (:mod:`solver.scenario.presets`)."""

    title: str = Field("", description="Short name of the parameter set.")
    source: str = Field("", description="Full citation of the source of the values.")
    description: str = Field("", description="What the vehicle is.")
    notes: str = Field("", description="Provenance flags ([SOURCE-ONLY]/[UNVERIFIED]) and chosen values.")


class PassengerVehicleParameters(_VehicleRecord):
    """A passenger car on two two-axle bogies: the 35-DOF vehicle of Zhai's model.

    Carbody, two bogie frames and four wheelsets, each with lateral, vertical, roll,
    pitch and yaw DOFs. Suspension stiffnesses and dampers are given **per axle box**
    (primary) and **per side of a bogie** (secondary), Zhai's convention
    (REFERENCE.md §4.1). Component triples are (x longitudinal, y lateral, z vertical).

    Heights: the carbody CG is ``wheel_radius + height_bogie_cg_above_axle +
    height_secondary_to_bogie_cg + height_carbody_cg`` above the rail top
    (:attr:`carbody_cg_height_above_rail`).
    """

    topology: Literal["two_axle_bogie"] = Field("two_axle_bogie", description="Vehicle topology.")

    mass_carbody: PositiveFloat = Field(description="Carbody mass Mc [kg].")
    mass_bogie: PositiveFloat = Field(description="Mass of one bogie frame Mt [kg].")
    mass_wheelset: PositiveFloat = Field(description="Mass of one wheelset Mw [kg].")
    inertia_carbody: Vector3 = Field(description="Carbody roll, pitch, yaw inertia (Jcx, Jcy, Jcz) [kg m^2].")
    inertia_bogie: Vector3 = Field(description="Bogie frame roll, pitch, yaw inertia (Jtx, Jty, Jtz) [kg m^2].")
    inertia_wheelset: Vector3 = Field(description="Wheelset roll, spin, yaw inertia (Jwx, Jwy, Jwz) [kg m^2].")
    primary_stiffness: Vector3 = Field(description="Primary stiffness per axle box (Kpx, Kpy, Kpz) [N/m].")
    primary_damping: Vector3NonNegative = Field(description="Primary damping per axle box (Cpx, Cpy, Cpz) [N s/m].")
    secondary_stiffness: Vector3 = Field(description="Secondary stiffness per side of a bogie (Ksx, Ksy, Ksz) [N/m].")
    secondary_damping: Vector3NonNegative = Field(
        description="Secondary damping per side of a bogie (Csx, Csy, Csz) [N s/m].")
    bogie_semi_distance: PositiveFloat = Field(description="Half the distance between bogie centres Lc [m].")
    wheelbase_semi: PositiveFloat = Field(description="Half the bogie wheelbase Lt [m].")
    wheel_radius: WheelRadius = Field(description="Nominal rolling radius at the tape circle R [m].")
    height_carbody_cg: PositiveFloat = Field(
        description="Height of the carbody CG above the secondary suspension plane HcB [m].")
    height_secondary_to_bogie_cg: float = Field(
        description="Height of the secondary suspension plane above the bogie frame CG HBt [m]; "
                    "negative = below it (VTCM: -0.081 m).")
    height_bogie_cg_above_axle: PositiveFloat = Field(
        description="Height of the bogie frame CG above the axle centre Htw [m].")
    primary_semi_span: PositiveFloat = Field(
        description="Lateral distance from the track centreline to each primary spring d_w [m].")
    secondary_semi_span: PositiveFloat = Field(
        description="Lateral distance from the track centreline to each secondary spring d_s [m].")
    anti_roll_stiffness: NonNegativeFloat = Field(
        description="Anti-roll bar stiffness per bogie Krx [N m/rad]; 0 = none.")
    yaw_damper: Optional[YawDamper] = Field(None, description="Anti-yaw dampers; None = none.")
    secondary_lateral_damper: Optional[SecondaryLateralDamper] = Field(
        None, description="Nonlinear secondary lateral damper with series stiffness; None = none "
                          "(the linear Csy of secondary_damping still acts).")
    primary_vertical_damper: Optional[VerticalDamper] = Field(
        None, description="Extra primary vertical damper per axle box; None = none.")
    secondary_vertical_damper: Optional[VerticalDamper] = Field(
        None, description="Extra secondary vertical damper per side of a bogie; None = none.")
    lateral_bump_stop: Optional[LateralBumpStop] = Field(
        None, description="Secondary lateral bump stop; None = not modelled.")

    @property
    def static_wheel_load(self) -> float:
        """Static wheel load ``P0 = (Mc + 2 Mt + 4 Mw) g / 8`` [N] (g = 9.80665 m/s^2)."""
        return (self.mass_carbody + 2.0 * self.mass_bogie + 4.0 * self.mass_wheelset) * GRAVITY / 8.0

    @property
    def total_mass(self) -> float:
        """Mass of the whole vehicle ``Mc + 2 Mt + 4 Mw`` [kg]."""
        return self.mass_carbody + 2.0 * self.mass_bogie + 4.0 * self.mass_wheelset

    @property
    def carbody_cg_height_above_rail(self) -> float:
        """Height of the carbody CG above the rail top [m] (wheel radius + Htw + HBt + HcB)."""
        return (self.wheel_radius + self.height_bogie_cg_above_axle + self.height_secondary_to_bogie_cg
                + self.height_carbody_cg)

    @property
    def axle_span(self) -> float:
        """Distance from the first to the last wheelset ``2 (Lc + Lt)`` [m]."""
        return 2.0 * (self.bogie_semi_distance + self.wheelbase_semi)


class WedgeDamper(StrictModel):
    """Friction wedges of a three-piece bogie: two per side, ahead of and behind the bolster end.

    Each wedge presses on the side frame column; the friction on the column face opposes
    the relative motion of bolster and side frame in the face's plane (vertical and
    lateral). The friction force limit is ``relative_friction`` times the vertical force
    of the spring nest (the "relative friction coefficient" of Chinese freight bogie
    design: friction force over spring load; for a variable-friction wedge as in the 转8A
    it follows the load). Each wedge carries half of it.
    """

    relative_friction: PositiveFloat = Field(
        description="Relative friction coefficient phi: friction force limit over the vertical spring-nest force [-].")
    semi_distance: PositiveFloat = Field(
        description="Longitudinal distance from the bolster end centre to each wedge [m].")


class AxleBoxAdapter(StrictModel):
    """Connection of a side frame pedestal to a wheelset journal (one per axle box).

    Without primary suspension (转8A) the side frame rests on the adapter: stiff vertical
    contact, and longitudinal/lateral play (``clearance``) within which the pedestal slides
    on the adapter with friction, then stiff stops. With a rubber primary pad (25 t bogies)
    ``stiffness`` is the pad's and the clearance stops still limit the travel.
    """

    stiffness: Vector3 = Field(
        description="Linear stiffness per axle box (x, y, z) [N/m]: the pad or, for a rigid adapter, the small "
                    "restoring stiffness within the play and the vertical contact stiffness.")
    damping: Vector3NonNegative = Field([0.0, 0.0, 0.0], description="Linear damping per axle box (x, y, z) [N s/m].")
    clearance: Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)] = Field(
        description="Free play (x, y) before the stops [m].")
    stop_stiffness: PositiveFloat = Field(description="Stiffness of the pedestal stops beyond the play [N/m].")
    friction: NonNegativeFloat = Field(
        description="Friction coefficient of the pedestal on the adapter (x, y sliding, normal = vertical load) "
                    "[-]; 0 = none.")


class CentrePlate(StrictModel):
    """Centre plate (bowl) between carbody and bolster: vertical contact, lateral/longitudinal
    restraint by the bowl rim and centre pin, friction torque against relative yaw."""

    radius: PositiveFloat = Field(description="Radius of the flat centre plate [m]; friction radius 2/3 of it.")
    friction: NonNegativeFloat = Field(description="Friction coefficient of the plate faces [-].")
    vertical_stiffness: PositiveFloat = Field(
        description="Contact stiffness of the whole plate [N/m], split over two compression-only points at "
                    "+-radius laterally (the carbody can rock on it).")
    lateral_stiffness: PositiveFloat = Field(
        description="Longitudinal and lateral stiffness of the bowl rim / centre pin [N/m].")
    height_above_rail: PositiveFloat = Field(description="Height of the centre plate face above the rail top [m].")


class SideBearer(StrictModel):
    """Side bearers with clearance between bolster and carbody, one each side of a bogie:
    compression-only contact beyond the gap, friction against sliding when in contact."""

    semi_span: PositiveFloat = Field(description="Lateral distance of each side bearer from the centreline [m].")
    clearance: NonNegativeFloat = Field(description="Vertical gap at rest [m].")
    stiffness: PositiveFloat = Field(description="Contact stiffness beyond the gap [N/m].")
    friction: NonNegativeFloat = Field(description="Friction coefficient when in contact (x, y sliding) [-].")


class FreightVehicleParameters(_VehicleRecord):
    """A freight wagon on two three-piece bogies (carbody, per bogie a bolster and two side
    frames, four wheelsets; 5 DOFs each: 55 DOFs).

    Per side of a bogie: one central spring nest (``spring_nest_stiffness``, plus the two
    wedge springs ``wedge_spring_stiffness`` vertically) between bolster end and side
    frame, and two friction wedges (:class:`WedgeDamper`). Carbody on each bolster by the
    centre plate (:class:`CentrePlate`) and side bearers (:class:`SideBearer`). Each side
    frame on two axle-box adapters (:class:`AxleBoxAdapter`). Component triples are
    (x longitudinal, y lateral, z vertical); heights are above the rail top.
    """

    topology: Literal["three_piece_bogie"] = Field(description="Vehicle topology.")

    mass_carbody: PositiveFloat = Field(description="Carbody mass Mc (with the load) [kg].")
    mass_bolster: PositiveFloat = Field(description="Mass of one bolster M_B [kg].")
    mass_side_frame: PositiveFloat = Field(description="Mass of one side frame M_1 [kg].")
    mass_wheelset: PositiveFloat = Field(description="Mass of one wheelset Mw [kg].")
    inertia_carbody: Vector3 = Field(description="Carbody roll, pitch, yaw inertia (Jcx, Jcy, Jcz) [kg m^2].")
    inertia_bolster: Vector3 = Field(description="Bolster roll, pitch, yaw inertia (JBx, JBy, JBz) [kg m^2].")
    inertia_side_frame: Vector3 = Field(
        description="Side frame roll, pitch, yaw inertia (J1x, J1y, J1z) [kg m^2]; J1x is not used (the model "
                    "gives the side frames a longitudinal DOF in place of roll).")
    inertia_wheelset: Vector3 = Field(description="Wheelset roll, spin, yaw inertia (Jwx, Jwy, Jwz) [kg m^2].")
    spring_nest_stiffness: Vector3 = Field(
        description="Central spring nest stiffness per side of a bogie (Ksx, Ksy, Ksz) [N/m], without the wedge springs.")
    wedge_spring_stiffness: NonNegativeFloat = Field(
        description="Vertical stiffness of one wedge spring Ksz1 [N/m] (two per side, in parallel with the nest).")
    spring_nest_damping: Vector3NonNegative = Field(
        [0.0, 0.0, 0.0], description="Viscous damping per side of a bogie in parallel with the nest (x, y, z) [N s/m].")
    wedge: WedgeDamper = Field(description="Friction wedges.")
    adapter: AxleBoxAdapter = Field(description="Side frame to wheelset connection, per axle box.")
    centre_plate: CentrePlate = Field(description="Centre plate.")
    side_bearer: SideBearer = Field(description="Side bearers.")
    friction_model: Literal["smoothed_coulomb", "elasto_plastic"] = Field(
        "smoothed_coulomb",
        description="Law of every friction element (wedges, centre plate, side bearers, pedestals): "
                    "'smoothed_coulomb' (-mu N v / sqrt(v^2 + v_s^2): cannot stick, a viscous damper mu N / v_s "
                    "below v_s) or 'elasto_plastic' (stick-slip: a pre-sliding spring mu N / delta in series "
                    "with a Coulomb slider whose position is a state; stuck wedges restrain the bogie's warp).")
    friction_smoothing_velocity: PositiveFloat = Field(
        0.005, description="Velocity v_s of the smoothed Coulomb law of every friction element [m/s] (the centre "
                           "plate uses v_s over its friction radius as a yaw rate); friction_model "
                           "'smoothed_coulomb' only.")
    presliding_displacement: PositiveFloat = Field(
        1.0e-4, description="Pre-sliding displacement delta of the elasto-plastic friction law [m]: the elastic "
                            "tangential deflection at break-out (tangential stiffness mu N / delta; the centre plate "
                            "uses delta over its friction radius as an angle); friction_model 'elasto_plastic' only.")
    bogie_semi_distance: PositiveFloat = Field(description="Half the distance between bogie centres Lc [m].")
    wheelbase_semi: PositiveFloat = Field(description="Half the bogie wheelbase Lt [m].")
    wheel_radius: WheelRadius = Field(description="Nominal rolling radius at the tape circle R [m].")
    side_frame_semi_span: PositiveFloat = Field(
        description="Lateral distance from the centreline to each side frame (half the journal centre distance) [m].")
    height_carbody_cg: PositiveFloat = Field(description="Carbody CG (with the load) above the rail top [m].")
    height_bolster_cg: PositiveFloat = Field(description="Bolster CG above the rail top [m].")
    height_side_frame_cg: PositiveFloat = Field(description="Side frame CG above the rail top [m].")
    height_spring_nest: PositiveFloat = Field(
        description="Height above the rail of the plane where the spring nest and wedges act laterally [m].")

    @model_validator(mode="after")
    def _check_geometry(self):
        problems = []
        if not self.height_carbody_cg > self.centre_plate.height_above_rail:
            problems.append((("height_carbody_cg",), f"height_carbody_cg={self.height_carbody_cg!r} m must lie above "
                                                     f"centre_plate.height_above_rail="
                                                     f"{self.centre_plate.height_above_rail!r} m", self.height_carbody_cg))
        if not self.centre_plate.height_above_rail > self.height_spring_nest:
            problems.append((("centre_plate", "height_above_rail"),
                             f"the centre plate ({self.centre_plate.height_above_rail!r} m) must lie above the "
                             f"spring nest plane height_spring_nest={self.height_spring_nest!r} m",
                             self.centre_plate.height_above_rail))
        if not self.side_bearer.semi_span < self.side_frame_semi_span:
            problems.append((("side_bearer", "semi_span"),
                             f"side_bearer.semi_span={self.side_bearer.semi_span!r} m must be inside the side frames "
                             f"(side_frame_semi_span={self.side_frame_semi_span!r} m)", self.side_bearer.semi_span))
        if not self.wedge.semi_distance < self.wheelbase_semi:
            problems.append((("wedge", "semi_distance"),
                             f"wedge.semi_distance={self.wedge.semi_distance!r} m must be shorter than "
                             f"wheelbase_semi={self.wheelbase_semi!r} m", self.wedge.semi_distance))
        if problems:
            _problems("FreightVehicleParameters", problems)
        return self

    @property
    def static_wheel_load(self) -> float:
        """Static wheel load ``P0 = (Mc + 2 M_B + 4 M_1 + 4 Mw) g / 8`` [N] (g = 9.80665 m/s^2)."""
        return self.total_mass * GRAVITY / 8.0

    @property
    def total_mass(self) -> float:
        """Mass of the whole wagon ``Mc + 2 M_B + 4 M_1 + 4 Mw`` [kg]."""
        return self.mass_carbody + 2.0 * self.mass_bolster + 4.0 * self.mass_side_frame + 4.0 * self.mass_wheelset

    @property
    def carbody_cg_height_above_rail(self) -> float:
        """Height of the carbody CG above the rail top [m]."""
        return self.height_carbody_cg

    @property
    def axle_span(self) -> float:
        """Distance from the first to the last wheelset ``2 (Lc + Lt)`` [m]."""
        return 2.0 * (self.bogie_semi_distance + self.wheelbase_semi)


#: Vehicle parameter classes by topology.
VEHICLE_TOPOLOGIES = {"two_axle_bogie": PassengerVehicleParameters, "three_piece_bogie": FreightVehicleParameters}

#: Inline vehicle parameters of either topology, told apart by ``topology``
#: (default ``"two_axle_bogie"``; see ``VehicleSpec._pick_topology``).
VehicleParameters = Union[PassengerVehicleParameters, FreightVehicleParameters]


# ------------------------------------------------------------------------------ track

class BallastedTrackParameters(StrictModel):
    """Ballasted track: two rails on discrete pads, sleepers, ballast blocks, subgrade.

    The model of REFERENCE.md §6: Euler-beam rails (vertical, lateral and torsional
    modes) on discrete pads; rigid sleepers with vertical, lateral and roll DOFs; one
    ballast block under each rail seat (vertical DOF) with Zhai's shear coupling; and
    subgrade springs. Pad values are per rail seat.
    """

    title: str = Field("", description="Short name of the parameter set.")
    source: str = Field("", description="Full citation of the source of the values.")
    description: str = Field("", description="What the track is.")
    notes: str = Field("", description="Provenance flags ([SOURCE-ONLY]/[UNVERIFIED]) and chosen values.")

    rail_mass: PositiveFloat = Field(description="Rail mass per unit length m_r [kg/m].")
    rail_young: PositiveFloat = Field(description="Rail Young's modulus E [Pa].")
    rail_inertia_vertical: PositiveFloat = Field(description="Second moment of area for vertical bending I_y [m^4].")
    rail_inertia_lateral: PositiveFloat = Field(description="Second moment of area for lateral bending I_z [m^4].")
    rail_polar_inertia: PositiveFloat = Field(description="Polar second moment of area I_0 [m^4].")
    rail_torsional_stiffness: PositiveFloat = Field(description="Torsional stiffness GK [N m^2].")
    rail_density: PositiveFloat = Field(description="Rail steel density rho_r [kg/m^3].")
    rail_torsion_arm_lateral_pad: PositiveFloat = Field(
        description="Vertical distance a from the lateral pad reaction to the rail torsion centre [m].")
    rail_pad_half_width: PositiveFloat = Field(
        description="Half distance b between the two vertical pad reactions under a rail [m].")
    sleeper_spacing: PositiveFloat = Field(description="Sleeper (fastener) spacing l_s [m].")
    pad_vertical_stiffness: PositiveFloat = Field(description="Pad/fastener vertical stiffness K_pv per rail seat [N/m].")
    pad_vertical_damping: PositiveFloat = Field(description="Pad vertical damping C_pv per rail seat [N s/m].")
    pad_lateral_stiffness: PositiveFloat = Field(description="Pad/fastener lateral stiffness K_ph per rail seat [N/m].")
    pad_lateral_damping: PositiveFloat = Field(description="Pad lateral damping C_ph per rail seat [N s/m].")
    sleeper_mass: PositiveFloat = Field(description="Mass of a whole sleeper M_s [kg].")
    sleeper_roll_inertia: PositiveFloat = Field(description="Sleeper roll inertia J_s [kg m^2].")
    sleeper_half_support_distance: PositiveFloat = Field(
        description="Lateral distance d from the track centre to each ballast support under the sleeper [m].")
    sleeper_ballast_lateral_stiffness: PositiveFloat = Field(
        description="Lateral stiffness K_bh between a sleeper and the ballast [N/m].")
    sleeper_ballast_lateral_damping: PositiveFloat = Field(
        description="Lateral damping C_bh between a sleeper and the ballast [N s/m].")
    ballast_mass: PositiveFloat = Field(description="Mass of one ballast block M_b (one under each rail seat) [kg].")
    ballast_stiffness: PositiveFloat = Field(description="Vertical ballast stiffness K_b per block [N/m].")
    ballast_damping: PositiveFloat = Field(description="Vertical ballast damping C_b per block [N s/m].")
    ballast_shear_stiffness: PositiveFloat = Field(description="Shear stiffness K_w between adjacent blocks [N/m].")
    ballast_shear_damping: PositiveFloat = Field(description="Shear damping C_w between adjacent blocks [N s/m].")
    subgrade_stiffness: PositiveFloat = Field(description="Subgrade stiffness K_f per block [N/m].")
    subgrade_damping: PositiveFloat = Field(description="Subgrade damping C_f per block [N s/m].")


# ------------------------------------------------------------------------------ overrides

def _strip_optional(ann):
    if typing.get_origin(ann) is Union:
        args = [a for a in typing.get_args(ann) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return ann


def _base_type(ann):
    while typing.get_origin(ann) is Annotated:
        ann = typing.get_args(ann)[0]
    return ann


def _is_number(ann) -> bool:
    return _base_type(ann) in (float, int)


def _is_vector(ann) -> bool:
    ann = _base_type(ann)
    return typing.get_origin(ann) is list and _is_number(typing.get_args(ann)[0])


def _override_targets(cls: type[BaseModel]) -> dict[str, tuple]:
    """Override name -> path into ``model_dump()`` for a parameter model class."""
    out: dict[str, tuple] = {}
    for name, info in cls.model_fields.items():
        ann = _strip_optional(info.annotation)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            for sub, sub_info in ann.model_fields.items():
                if _is_number(sub_info.annotation):
                    out[f"{name}.{sub}"] = (name, sub)
                elif _is_vector(_strip_optional(sub_info.annotation)):
                    # vectors of elements ("adapter.stiffness.x"): (x, y, z) or (x, y)
                    for i, axis in enumerate("xyz"):
                        out[f"{name}.{sub}.{axis}"] = (name, sub, i)
                        out[f"{name}.{sub}.{i}"] = (name, sub, i)
        elif _is_vector(ann):
            # The vectors are (x, y, z) triples; "primary_stiffness.z" == "primary_stiffness.2".
            for i, axis in enumerate("xyz"):
                out[f"{name}.{axis}"] = (name, i)
                out[f"{name}.{i}"] = (name, i)
        elif _is_number(ann) or typing.get_origin(ann) is Literal:
            out[name] = (name,)  # numbers, and choices such as friction_model
    return out


def override_names(cls: type[BaseModel]) -> list[str]:
    """Names accepted in ``overrides`` for a parameter model class.

    Scalars and choices by field name (``"mass_carbody"``, ``"friction_model"``), vector
    components as ``"name.x"`` /
    ``"name.y"`` / ``"name.z"`` (or ``"name.0"`` ... ``"name.2"``), and scalar fields of
    optional elements as ``"element.field"`` (``"yaw_damper.semi_span"``).
    """
    return list(_override_targets(cls))


def apply_overrides(parameters: BaseModel, overrides: dict[str, float]):
    """Apply ``overrides`` to a parameter set and validate the result.

    Parameters
    ----------
    parameters : PassengerVehicleParameters or BallastedTrackParameters
        The base parameter set (not modified).
    overrides : dict of str to float
        New values in SI units, by the names of :func:`override_names`.

    Returns
    -------
    (model, problems)
        The new parameter set (None if there are problems) and a list of
        ``(override name, message)``.
    """
    cls = type(parameters)
    targets = _override_targets(cls)
    data = parameters.model_dump()
    problems: list[tuple[str, str]] = []
    visible = [n for n in targets if not re.search(r"\.\d$", n)]
    for key, value in overrides.items():
        path = targets.get(key)
        if path is None:
            hint = did_you_mean(key, visible, cutoff=0.5)
            problems.append((key, f"unknown override {key!r} for {cls.__name__}{hint}"))
            continue
        if len(path) == 1:
            data[path[0]] = value
        elif isinstance(path[1], int):
            data[path[0]] = list(data[path[0]])
            data[path[0]][path[1]] = value
        elif data[path[0]] is None:
            problems.append((key, f"cannot override {key!r}: the parameter set has no {path[0]!r}; "
                                  f"give the whole element under 'parameters'"))
        elif len(path) == 3:
            vec = list(data[path[0]][path[1]])
            if path[2] >= len(vec):
                problems.append((key, f"{path[0]}.{path[1]} has {len(vec)} components; {key!r} is not one"))
            else:
                vec[path[2]] = value
                data[path[0]][path[1]] = vec
        else:
            data[path[0]][path[1]] = value
    # Validate even when some names were bad, so that every problem is reported at once.
    try:
        new = cls.model_validate(data)
    except ValidationError as exc:
        by_path = {targets[k]: k for k in overrides if k in targets}
        for e in exc.errors():
            loc = tuple(e["loc"])
            key = by_path.get(loc) or by_path.get(loc[:2]) or ".".join(str(p) for p in loc)
            problems.append((key, e["msg"]))
        return None, problems
    return (None, problems) if problems else (new, [])


def _resolve_spec(spec, kind: str, copy: bool = True):
    """The parameter set of a VehicleSpec / TrackSpec, or raise located problems.

    ``copy=False`` may return the shared cached preset: only for checks that read it.
    """
    from solver.scenario.presets import PresetError, get_preset

    if spec.parameters is not None:
        base = spec.parameters
    else:
        try:
            base = get_preset(kind, spec.preset, copy=copy)
        except PresetError as exc:
            _problems(type(spec).__name__, [(("preset",), str(exc), spec.preset)])
    if not spec.overrides:
        return base
    new, problems = apply_overrides(base, spec.overrides)
    if problems:
        _problems(type(spec).__name__, [(("overrides", key), msg, spec.overrides.get(key)) for key, msg in problems])
    return new


class _ParameterSpec(StrictModel):
    preset: Optional[str] = Field(None, description="Name of a preset (case-insensitive).")
    overrides: dict[str, Union[float, str]] = Field(
        default_factory=dict,
        description="New values (SI) for fields of the preset or of 'parameters': scalars and choices (such as "
                    "friction_model) by name, vector components as 'name.x|y|z', fields of optional elements as "
                    "'element.field'.")

    @field_validator("overrides", mode="before")
    @classmethod
    def _no_bool_overrides(cls, value):
        if isinstance(value, dict):
            for key, v in value.items():
                if isinstance(v, bool):
                    raise ValueError(f"override {key!r}: expected a number or a name, got {str(v).lower()}")
        return value

    @model_validator(mode="after")
    def _check_resolves(self):
        if (self.preset is None) == (self.parameters is None):
            given = "both were given" if self.preset is not None else "neither was given"
            _problems(type(self).__name__, [((), f"give exactly one of 'preset' or 'parameters'; {given}", None)])
        _resolve_spec(self, self._kind, copy=False)
        return self


class VehicleSpec(_ParameterSpec):
    """The vehicle: ``{preset = "..."}`` or ``{parameters = {...}}``, plus ``overrides``."""

    _kind: ClassVar[str] = "vehicle"

    @model_validator(mode="before")
    @classmethod
    def _pick_topology(cls, data):
        # The parameter class follows "topology" (errors keep the plain field path,
        # which a tagged union would prefix with the tag).
        if not (isinstance(data, dict) and isinstance(data.get("parameters"), dict)):
            return data
        params = data["parameters"]
        topology = params.get("topology", "two_axle_bogie")
        if topology not in VEHICLE_TOPOLOGIES:
            _problems("VehicleSpec", [(("parameters", "topology"),
                                       f"unknown vehicle topology {topology!r}; use "
                                       + " or ".join(repr(t) for t in VEHICLE_TOPOLOGIES), topology)])
        try:
            parsed = VEHICLE_TOPOLOGIES[topology].model_validate(params)
        except ValidationError as exc:
            raise ValidationError.from_exception_data(
                "VehicleSpec", [{**_reissue(e), "loc": ("parameters",) + tuple(e["loc"])} for e in exc.errors()]
            ) from None
        return {**data, "parameters": parsed}

    parameters: Optional[VehicleParameters] = Field(
        None, description="Inline vehicle parameters (topology 'two_axle_bogie' (default) or 'three_piece_bogie').")

    @property
    def resolved(self) -> PassengerVehicleParameters | FreightVehicleParameters:
        """The parameter set with the overrides applied."""
        return _resolve_spec(self, "vehicle")


class TrackSpec(_ParameterSpec):
    """The track: ``{preset = "..."}`` or ``{parameters = {...}}``, plus ``overrides``."""

    _kind: ClassVar[str] = "track"
    parameters: Optional[BallastedTrackParameters] = Field(None, description="Inline track parameters.")

    @property
    def resolved(self) -> BallastedTrackParameters:
        """The parameter set with the overrides applied."""
        return _resolve_spec(self, "track")


# ------------------------------------------------------------------------------ paths

def _resolve_path(text: str, info: ValidationInfo) -> str:
    path = Path(text).expanduser()
    base = (info.context or {}).get("base_dir") if info is not None else None
    if not path.is_absolute():
        path = (Path(base) if base is not None else Path.cwd()) / path
    return str(path.resolve())


# ------------------------------------------------------------------------------ wheel/rail

NormalLaw = Literal["zhai_lm", "zhai_tb", "hertz"]
CreepLawName = Literal["shen_hedrick_elkins", "kalker_linear", "fastsim", "polach"]


class WheelRailSettings(StrictModel):
    """Model options of the wheel/rail contact (seed paper §3).

    Profiles are built-in names of :func:`solver.contact.profiles.builtin_names` or
    paths to profile files (relative paths against the scenario's folder). The right
    wheel/rail default to the mirror image of the left one.
    """

    wheel: str = Field("LMA", description="Wheel profile: built-in name or file path.")
    rail: str = Field("CHN60", description="Rail profile: built-in name or file path (stored upright).")
    wheel_right: Optional[str] = Field(None, description="Right wheel profile; None = same as 'wheel'.")
    rail_right: Optional[str] = Field(None, description="Right rail profile; None = same as 'rail'.")
    wheel_radius: Optional[WheelRadius] = Field(
        None, description="Rolling radius at the tape circle [m]; None = the vehicle's wheel_radius.")
    gauge: PositiveFloat = Field(1.435, description="Track gauge [m], measured gauge_height below the rail top.")
    gauge_height: PositiveFloat = Field(0.016, description="Depth of the gauge point below the rail top [m].")
    back_to_back: PositiveFloat = Field(1.353, description="Wheel back-to-back distance [m].")
    tape_offset: PositiveFloat = Field(0.070, description="Tape circle distance from the wheel flange back [m].")
    cant: Slope = Field(0.025, description="Rail inclination as a slope (tan of the angle), e.g. '1/40' = 0.025.")
    normal_law: NormalLaw = Field(
        "zhai_lm", description="Normal contact law: 'zhai_lm' / 'zhai_tb' (Zhai's Hertz constant G for "
                               "worn-type / conical treads) or 'hertz' (from the local curvatures).")
    creep_law: CreepLawName = Field("shen_hedrick_elkins", description="Tangential creep law.")
    friction: float = Field(0.3, gt=0.0, le=1.0, description="Wheel/rail friction coefficient [-].")
    young: PositiveFloat = Field(2.06e11, description="Young's modulus of wheel and rail steel [Pa].")
    poisson: float = Field(0.28, gt=0.0, lt=0.5, description="Poisson's ratio of wheel and rail steel [-].")
    torsion_centre_depth: PositiveFloat = Field(
        0.09453, description="Depth of the rail torsion centre below the rail top h_r [m].")

    @field_validator("wheel", "rail", "wheel_right", "rail_right")
    @classmethod
    def _check_profile(cls, value, info: ValidationInfo):
        if value is None:
            return value
        from solver.contact.profiles import load_profile, looks_like_path

        kind = "wheel" if info.field_name.startswith("wheel") else "rail"
        spec = _resolve_path(value, info) if looks_like_path(value) else value
        try:
            load_profile(spec, kind)
        except (ValueError, OSError) as exc:
            raise ValueError(str(exc)) from None
        return spec

    @field_validator("cant")
    @classmethod
    def _check_cant(cls, value):
        if abs(value) > 0.2:
            raise ValueError(f"rail cant {value!r} is steeper than 1/5 (limit |slope| <= 0.2)")
        return value

    @model_validator(mode="after")
    def _check_geometry(self):
        problems = []
        if not 0.9 <= self.gauge <= 1.8:
            problems.append((("gauge",), f"gauge {self.gauge!r} m is outside 0.9-1.8 m", self.gauge))
        if not self.gauge_height < 0.03:
            problems.append((("gauge_height",), f"gauge_height {self.gauge_height!r} m is not below 0.03 m",
                             self.gauge_height))
        if not 0.8 <= self.back_to_back < self.gauge:
            problems.append((("back_to_back",), f"back_to_back {self.back_to_back!r} m must lie in 0.8 m ... "
                                                f"gauge ({self.gauge!r} m)", self.back_to_back))
        if problems:
            _problems("WheelRailSettings", problems)
        return self

    @property
    def cant_angle(self) -> float:
        """Rail inclination angle ``atan(cant)`` [rad]."""
        return math.atan(self.cant)

    @property
    def creep_law_code(self) -> int:
        """Kernel code of the creep law (:class:`solver.contact.creep.CreepLaw`)."""
        from solver.contact.creep import CreepLaw

        return int(CreepLaw[self.creep_law.upper()])


# ------------------------------------------------------------------------------ line

class LineSection(StrictModel):
    """One section of the line, in running order.

    ``radius``, ``cant`` and ``direction`` belong to curves only (after validation a
    curve always has ``cant`` (default 0 m) and ``direction`` (default ``"left"``) set; the
    other types have None). A transition takes its curvature and cant ramps from its
    neighbours (:class:`solver.line.Transition`).
    """

    type: Literal["tangent", "transition", "curve"] = Field(description="Section type.")
    length: PositiveFloat = Field(description="Section length [m].")
    radius: Optional[PositiveFloat] = Field(None, description="Curve radius [m] (curves only).")
    cant: Optional[float] = Field(
        None, description="Superelevation of the outer rail [m] over rail_centre_distance (curves only; "
                          "default 0). Not the rail inclination of wheel_rail.cant.")
    direction: Optional[Literal["left", "right"]] = Field(
        None, description="Direction the curve turns to in the running direction (curves only; default 'left').")

    @model_validator(mode="after")
    def _check_kind(self):
        problems = []
        if self.type == "curve":
            if self.radius is None:
                problems.append((("radius",), "a curve needs a radius [m]", None))
        else:
            for name in ("radius", "cant", "direction"):
                if getattr(self, name) is not None:
                    problems.append(((name,), f"a {self.type} has no {name}; only curves do "
                                              f"(a transition ramps between its neighbours)", getattr(self, name)))
        if problems:
            _problems("LineSection", problems)
        if self.type == "curve":
            # Store the curve defaults, so that consumers never see None on a curve.
            if self.cant is None:
                self.cant = 0.0
            if self.direction is None:
                self.direction = "left"
        return self

    def to_section(self):
        """The :mod:`solver.line` section object."""
        if self.type == "tangent":
            return Tangent(self.length)
        if self.type == "transition":
            return Transition(self.length)
        return Curve(self.length, self.radius, 0.0 if self.cant is None else self.cant,
                     self.direction or "left")


#: The longest line [m]: the engine tabulates it every 0.25 m (about 200 bytes a metre).
LINE_LENGTH_MAX = 1.0e6


class LineSpec(StrictModel):
    """The track line: sections in running order from s = 0 (:class:`solver.line.Line`)."""

    sections: list[LineSection] = Field(min_length=1, description="Sections in running order.")
    rail_centre_distance: PositiveFloat = Field(
        1.5, description="Lateral distance between the rail centres over which cant heights are measured [m].")

    @model_validator(mode="after")
    def _check_line(self):
        if self.total_length > LINE_LENGTH_MAX:
            # (before the Line check, which tabulates the line)
            _problems("LineSpec", [(("sections",), f"the line is {self.total_length:g} m long; at most "
                                                   f"{LINE_LENGTH_MAX:g} m (it is tabulated every 0.25 m)", None)])
        error = _line_error(self)
        if error:
            _problems("LineSpec", [(("sections",), error, None)])
        return self

    def to_line(self) -> Line:
        """The :class:`solver.line.Line` (validated by ``Line.validate``)."""
        return Line([s.to_section() for s in self.sections], rail_centre_distance=self.rail_centre_distance)

    @property
    def total_length(self) -> float:
        """Length of the line [m]."""
        return float(sum(s.length for s in self.sections))


_LINE_ERRORS: dict = {}  # line spec JSON -> its Line error (None: valid)
_FILE_ERRORS: dict = {}  # (path, mtime_ns, size) of a measured irregularity file -> its error


def _remembered_error(cache: dict, key, check) -> str | None:
    """The message of the ValueError ``check()`` raises (None if it passes), remembered in
    ``cache`` by ``key`` (at most 256 entries). For checks that are dear next to the rest
    of a validation and see the same input again and again: a service validates the
    same line job after job, a sweep validates every case."""
    if key not in cache:
        try:
            check()
            error = None
        except ValueError as exc:
            error = str(exc)
        if len(cache) >= 256:
            cache.clear()
        cache[key] = error
    return cache[key]


def _line_error(spec: LineSpec) -> str | None:
    """Why ``spec`` is not a valid :class:`solver.line.Line` (None if it is); building the
    Line is a quarter of a scenario's validation (0.1 ms)."""
    return _remembered_error(_LINE_ERRORS, spec.model_dump_json(), spec.to_line)


def _measured_file_error(value: str, resolved: str) -> str | None:
    """Why the measured irregularity file ``resolved`` (given as ``value``) cannot be read
    (None if it can): read in full, remembered while the file is unchanged."""
    from solver.excitation.irregularity import read_measured_irregularity

    def check():
        try:
            read_measured_irregularity(resolved)
        except OSError as exc:
            raise ValueError(f"{value}: cannot be read ({exc.strerror or exc})") from None
        except UnicodeDecodeError as exc:
            raise ValueError(f"{value}: not a UTF-8 text file ({exc.reason} at byte {exc.start})") from None

    st = Path(resolved).stat()
    return _remembered_error(_FILE_ERRORS, (resolved, st.st_mtime_ns, st.st_size), check)


# ------------------------------------------------------------------------------ irregularities

class CosineIrregularity(StrictModel):
    """Isolated or repeated cosine wave of the seed paper, Eqs. (15)/(16).

    ``Z (or Y) = 0.5 A (1 - cos(2 pi X / lambda))`` from ``start`` over ``count``
    wavelengths; a positive vertical amplitude lowers the rail (a dip, z down), a
    positive alignment amplitude moves it toward +y (right).
    """

    type: Literal["cosine"] = "cosine"
    kind: Literal["vertical", "alignment"] = Field(description="Vertical profile (Eq. 15) or alignment (Eq. 16).")
    amplitude_mm: float = Field(description="Peak-to-peak value A [mm] (the peak of the wave).")
    wavelength: PositiveFloat = Field(description="Wavelength lambda [m].")
    start: float = Field(description="Distance along the line where the first wave begins [m].")
    count: int = Field(1, ge=1, le=10_000, description="Number of consecutive full waves (1 = isolated wave; "
                                                      "at most 10000: each is tabulated with 200 points).")
    rails: Literal["both", "left", "right"] = Field("both", description="Which rail(s) carry the wave.")

    @field_validator("amplitude_mm")
    @classmethod
    def _check_amplitude(cls, value):
        from solver.excitation.irregularity import IRREGULARITY_MAX

        # (beyond the loosest track class's limits; a 500 mm dip ran until the wheelsets ran away)
        if abs(value) > IRREGULARITY_MAX * 1e3:
            raise ValueError(f"amplitude_mm={value!r} mm is beyond {IRREGULARITY_MAX * 1e3:g} mm, more than any "
                             f"track class allows (FRA class 1: 127 mm of alignment, 76 mm of profile)")
        return value

    def build(self, ds: float | None = None):
        """The :class:`solver.excitation.TrackIrregularity` of this wave (grid spacing ``ds`` [m])."""
        from solver.excitation.irregularity import cosine_irregularity

        return cosine_irregularity(self.kind, self.amplitude_mm * 1e-3, self.wavelength, self.start,
                                   self.count, self.rails, ds)


class RandomIrregularity(StrictModel):
    """Random irregularity sampled from a PSD family (:func:`solver.excitation.random_irregularity`)."""

    type: Literal["random"] = "random"
    spectrum: Literal["fra", "german", "china_trunk", "china_highspeed"] = Field(description="PSD family.")
    level: Union[int, str, None] = Field(
        None, description="FRA class 1-6, German 'low'/'high', none for the Chinese spectra.")
    components: Optional[list[str]] = Field(
        None, description="Components to sample (vertical, alignment, cross_level, gauge; china_trunk also "
                          "vertical_left ...); None = the family's default set.")
    wavelength_min: PositiveFloat = Field(1.0, description="Shortest wavelength of the band [m].")
    wavelength_max: PositiveFloat = Field(50.0, description="Longest wavelength of the band [m].")
    seed: int = Field(1, ge=0, description="Random seed of the phases.")
    lead_in: NonNegativeFloat = Field(20.0, description="Raised-cosine ramp from perfect track at the start [m].")

    @model_validator(mode="after")
    def _check_psd(self):
        from solver.excitation.irregularity import default_components
        from solver.excitation.psd import FAMILIES, psd_function

        problems = []
        try:
            self.level = psd_function(self.spectrum, FAMILIES[self.spectrum][0], self.level).level
        except ValueError as exc:
            problems.append((("level",), str(exc), self.level))
        if not problems:
            comps = self.components if self.components is not None else list(default_components(self.spectrum))
            if not comps:
                problems.append((("components",), "components is empty; omit it for the family's default set", []))
            seen = set()
            for j, comp in enumerate(comps):
                if comp in seen:
                    problems.append((("components", j), f"component {comp!r} is repeated", comp))
                seen.add(comp)
                try:
                    psd_function(self.spectrum, comp, self.level)
                except ValueError as exc:
                    problems.append((("components", j), str(exc), comp))
        if not self.wavelength_min < self.wavelength_max:
            problems.append((("wavelength_min",), f"wavelength_min={self.wavelength_min!r} m must be shorter than "
                                                  f"wavelength_max={self.wavelength_max!r} m", self.wavelength_min))
        if problems:
            _problems("RandomIrregularity", problems)
        return self

    def build(self, length: float, ds: float | None = None, s0: float = 0.0):
        """A :class:`solver.excitation.TrackIrregularity` sample over ``[s0, s0 + length]`` [m]
        on a grid of ``ds`` [m] (default the engine's,
        :func:`solver.excitation.irregularity.random_grid_spacing`)."""
        from solver.excitation.irregularity import random_grid_spacing, random_irregularity

        if ds is None:
            ds = random_grid_spacing(self.wavelength_min)

        return random_irregularity(self.spectrum, self.level, self.components, length=length, ds=ds,
                                   wavelength_min=self.wavelength_min, wavelength_max=self.wavelength_max,
                                   seed=self.seed, lead_in=self.lead_in, s0=s0)


class FileIrregularity(StrictModel):
    """Measured irregularity from a CSV file (:func:`solver.excitation.read_measured_irregularity`)."""

    type: Literal["file"] = "file"
    path: str = Field(description="CSV file; a relative path is resolved against the scenario file's folder.")

    @field_validator("path")
    @classmethod
    def _check_path(cls, value, info: ValidationInfo):
        resolved = _resolve_path(value, info)
        if Path(resolved).is_dir():
            raise ValueError(f"{value}: is a folder, not a CSV file (looked for {resolved})")
        if not Path(resolved).is_file():
            raise ValueError(f"{value}: no such file (looked for {resolved})")
        # Read it now, so that a malformed file is refused with the scenario, naming this
        # field, rather than when the run starts (the run reads it again).
        error = _measured_file_error(value, resolved)
        if error:
            raise ValueError(error)
        return resolved

    def build(self, ds: float | None = None):
        """The :class:`solver.excitation.TrackIrregularity` read from the file."""
        from solver.excitation.irregularity import read_measured_irregularity

        return read_measured_irregularity(self.path, ds)


Irregularity = Annotated[Union[CosineIrregularity, RandomIrregularity, FileIrregularity],
                         Field(discriminator="type")]


# ------------------------------------------------------------------------------ run and solver

class RunSettings(StrictModel):
    """Speed and extent of the run: exactly one of ``distance`` or ``duration``."""

    speed_kmh: PositiveFloat = Field(description="Constant running speed [km/h].")
    distance: Optional[PositiveFloat] = Field(None, description="Distance run by the vehicle [m].")
    duration: Optional[PositiveFloat] = Field(None, description="Simulated time [s].")
    start: NonNegativeFloat = Field(
        0.0, description="Position of the leading wheelset on the line at t = 0 [m]; the whole car must stand "
                         "on tangent track or inside one circular curve (the run starts settled there).")

    @model_validator(mode="after")
    def _exactly_one(self):
        if (self.distance is None) == (self.duration is None):
            given = "both were given" if self.distance is not None else "neither was given"
            raise ValueError(f"give exactly one of run.distance [m] or run.duration [s]; {given}")
        return self

    @property
    def speed(self) -> float:
        """Speed [m/s]."""
        return self.speed_kmh / 3.6

    @property
    def total_distance(self) -> float:
        """Distance run [m] (from ``distance`` or ``duration * speed``)."""
        return self.distance if self.distance is not None else self.duration * self.speed

    @property
    def total_duration(self) -> float:
        """Simulated time [s] (from ``duration`` or ``distance / speed``)."""
        return self.duration if self.duration is not None else self.distance / self.speed


def _check_rail_modes(value):
    """A positive count of vertical rail modes, or [vertical, lateral, torsion] counts."""
    if value is None:
        return value
    if isinstance(value, int) and not isinstance(value, bool) and value >= 1:
        return value
    if isinstance(value, (list, tuple)) and len(value) == 3 and \
            all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in value):
        return list(value)
    raise ValueError(f"rail_modes must be a positive number of vertical modes or three positive counts "
                     f"[vertical, lateral, torsion], got {value!r}")


#: The most rail modes per sleeper bay in the window, per direction (half wavelengths
#: down to an eighth of a bay; the track's static check converges there, 480 modes on
#: 120 bays, tests/validation/test_track.py).
MODES_PER_BAY_MAX = 4

#: The most output samples in one kernel call (``chunk_duration * output_rate_hz``): the
#: output buffer of a chunk has a row of about 600 values per sample, 20000 rows are
#: about 100 MB (chunk_duration = 1e9 s asked for 8 PiB and died with a MemoryError).
CHUNK_ROWS_MAX = 20_000

#: ``solver.rail_modes``: vertical count, or [vertical, lateral, torsion].
RailModes = Annotated[Union[PositiveInt, Annotated[list[PositiveInt], Field(min_length=3, max_length=3)]],
                      BeforeValidator(_check_rail_modes)]


class SolverSettings(StrictModel):
    """Time integration (Zhai's explicit method), track window and output."""

    dt: PositiveFloat = Field(1.0e-4, description="Time step [s]; its stability is checked by the engine.")
    rail_modes: Optional[RailModes] = Field(
        None, description="Rail modes in the track window: a number (the vertical modes; lateral and torsion "
                          "keep the engine's counts) or [vertical, lateral, torsion]. None = the engine's "
                          "1.2, 1/2 and 1/4 times window_sleepers. More lateral and torsion modes represent the "
                          "rail's bending and roll under a wheel better and need a smaller dt (docs/engine.md, "
                          "Track).")
    window_sleepers: int = Field(120, ge=40, le=2000, description="Sleeper bays in the moving track window [-].")
    output_rate_hz: PositiveFloat = Field(2000.0, description="Output sample rate [Hz].")
    output_filter: Literal["mean", "sample"] = Field(
        "mean", description="Decimation to the output rate: 'mean' averages the steps of each output "
                            "interval (a boxcar anti-alias filter), 'sample' keeps every n-th step.")
    chunk_duration: PositiveFloat = Field(0.1, description="Simulated time per kernel call [s].")
    channels: list[str] = Field(default_factory=lambda: ["*"], min_length=1,
                                description="Glob patterns of the channel names to record.")

    @model_validator(mode="after")
    def _check_rates(self):
        problems = []
        if self.output_rate_hz * self.dt > 1.0 + 1e-9:
            problems.append((("output_rate_hz",), f"output_rate_hz={self.output_rate_hz!r} Hz exceeds the step rate "
                                                  f"1/dt = {1.0 / self.dt:g} Hz", self.output_rate_hz))
        rows = self.chunk_duration * min(self.output_rate_hz, 1.0 / self.dt)
        if rows > CHUNK_ROWS_MAX:
            problems.append((("chunk_duration",), f"chunk_duration={self.chunk_duration!r} s holds {rows:.3g} output "
                                                  f"samples at {self.output_rate_hz:g} Hz; at most {CHUNK_ROWS_MAX} "
                                                  f"(the kernel's output buffer holds one chunk)",
                             self.chunk_duration))
        if self.chunk_duration < self.dt:
            problems.append((("chunk_duration",), f"chunk_duration={self.chunk_duration!r} s is shorter than "
                                                  f"dt = {self.dt!r} s", self.chunk_duration))
        for j, pattern in enumerate(self.channels):
            if not pattern.strip():
                problems.append((("channels", j), "empty channel pattern", pattern))
        # Half wavelengths below an eighth of a bay describe nothing the discrete supports
        # resolve, and the arrays grow with the square of the count (the window shift).
        most = MODES_PER_BAY_MAX * self.window_sleepers
        counts = [self.rail_modes] if isinstance(self.rail_modes, int) else (self.rail_modes or [])
        if any(n > most for n in counts):
            problems.append((("rail_modes",), f"rail_modes {self.rail_modes!r}: at most {MODES_PER_BAY_MAX} modes per "
                                              f"sleeper bay, {most} for window_sleepers = {self.window_sleepers}",
                             self.rail_modes))
        if problems:
            _problems("SolverSettings", problems)
        return self


# ------------------------------------------------------------------------------ scenario

class Scenario(StrictModel):
    """One simulation: vehicle, track, wheel/rail model, line, irregularities, run, solver.

    Load with :func:`solver.scenario.load_scenario` (TOML, JSON or a dict). Relative file
    paths are resolved against the ``base_dir`` of the validation context.
    """

    title: str = Field("", description="Short title.")
    description: str = Field("", description="What the scenario reproduces (cite the source).")
    vehicle: VehicleSpec = Field(description="Vehicle parameter set.")
    track: TrackSpec = Field(description="Track parameter set.")
    wheel_rail: WheelRailSettings = Field(default_factory=WheelRailSettings, description="Wheel/rail model options.")
    line: LineSpec = Field(description="Track line.")
    irregularities: list[Irregularity] = Field(default_factory=list, description="Track irregularities (summed).")
    run: RunSettings = Field(description="Speed and extent of the run.")
    solver: SolverSettings = Field(default_factory=SolverSettings, description="Solver settings.")

    @model_validator(mode="after")
    def _check_cross_fields(self):
        problems = []
        # Read-only here: no copy of a preset (this runs for every submitted job).
        vehicle = _resolve_spec(self.vehicle, "vehicle", copy=False)
        track = _resolve_spec(self.track, "track", copy=False)
        window = self.solver.window_sleepers * track.sleeper_spacing
        window_why = (f"(track window = solver.window_sleepers {self.solver.window_sleepers} x track "
                      f"sleeper_spacing {track.sleeper_spacing:g} m = {window:g} m)")
        window_text = f"the track window length {window:g} m {window_why}"
        if window <= vehicle.axle_span:
            problems.append((("solver", "window_sleepers"),
                             f"{window_text} does not exceed the vehicle's axle span 2(Lc + Lt) = "
                             f"{vehicle.axle_span:g} m; raise solver.window_sleepers", self.solver.window_sleepers))
        from solver.excitation.irregularity import check_band

        for i, irr in enumerate(self.irregularities):
            if isinstance(irr, RandomIrregularity):
                try:
                    # ds is chosen by the engine (<= wavelength_min/4); only the band and the
                    # window are checked here.
                    check_band(irr.wavelength_min, irr.wavelength_max, window, irr.wavelength_min / 4.0)
                except ValueError as exc:
                    problems.append((("irregularities", i, "wavelength_max"), f"{exc} {window_why}",
                                     irr.wavelength_max))
            elif isinstance(irr, CosineIrregularity) and irr.wavelength > window:
                problems.append((("irregularities", i, "wavelength"),
                                 f"wavelength={irr.wavelength!r} m is longer than {window_text}; lengthen the window",
                                 irr.wavelength))
            # The wheel meets the track every V dt: a shorter wave than two steps of travel
            # would be sampled below Nyquist and alias (no result of it could be trusted).
            shortest = irr.wavelength if isinstance(irr, CosineIrregularity) else getattr(irr, "wavelength_min", None)
            travel = 2.0 * self.run.speed_kmh / 3.6 * self.solver.dt
            if shortest is not None and shortest < travel:
                field = "wavelength" if isinstance(irr, CosineIrregularity) else "wavelength_min"
                problems.append((("irregularities", i, field),
                                 f"{field}={shortest!r} m is shorter than two time steps of travel, 2 V dt = "
                                 f"{travel:g} m at {self.run.speed_kmh:g} km/h and dt {self.solver.dt:g} s: the "
                                 f"wheels would sample it below Nyquist; lower solver.dt or lengthen the wave",
                                 shortest))
        # A run shorter than one output interval records t = 0 only: a result with no
        # history, summarised as if it were one.
        interval = 1.0 / self.solver.output_rate_hz
        if self.run.total_duration < interval:
            field = "distance" if self.run.distance is not None else "duration"
            problems.append((("run", field),
                             f"the run lasts {self.run.total_duration:g} s, shorter than one output interval "
                             f"1/solver.output_rate_hz = {interval:g} s: nothing after t = 0 would be recorded",
                             getattr(self.run, field)))
        length = self.line.total_length
        if self.run.start >= length:
            problems.append((("run", "start"), f"run.start={self.run.start!r} m is not on the line "
                                               f"(line length {length:g} m)", self.run.start))
        else:
            end = self.run.start + self.run.total_distance
            if end > length * (1.0 + 1e-9):
                field = "distance" if self.run.distance is not None else "duration"
                problems.append((("run", field),
                                 f"the leading wheelset would reach s = {end:g} m (run.start {self.run.start:g} m + "
                                 f"{self.run.total_distance:g} m run), beyond the end of the line at {length:g} m; "
                                 f"shorten the run or lengthen the line", getattr(self.run, field)))
        if problems:
            _problems("Scenario", problems)
        return self

    # Convenience accessors for the assembler.
    @property
    def vehicle_parameters(self) -> PassengerVehicleParameters:
        """The vehicle parameter set with overrides applied."""
        return self.vehicle.resolved

    @property
    def track_parameters(self) -> BallastedTrackParameters:
        """The track parameter set with overrides applied."""
        return self.track.resolved

    @property
    def wheel_radius(self) -> float:
        """Rolling radius at the tape circle [m]: ``wheel_rail.wheel_radius`` or the vehicle's."""
        if self.wheel_rail.wheel_radius is not None:
            return self.wheel_rail.wheel_radius
        return self.vehicle_parameters.wheel_radius

    @property
    def track_window_length(self) -> float:
        """Length of the moving track window ``window_sleepers * sleeper_spacing`` [m]."""
        return self.solver.window_sleepers * self.track_parameters.sleeper_spacing
