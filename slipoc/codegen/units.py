"""Layout and units of every argument of the exportable Functions.

The generated C header documents each input and output: what it is, its
shape and storage order, and the unit of every component. The names and
shapes come from the Function itself (``name_in``/``name_out``,
``sparsity_in``); what a name *means* lives here, per model family, because
the same name (``p``, say) means different vectors in different models.

A :class:`Arg` either lists its components as ``(name, unit)`` pairs (vectors
and scalars) or, for a Jacobian, names the output and input it differentiates
so that the unit of entry (i, j) is derived: ``[of_i] / [wrt_j]``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Arg:
    """Meaning of one Function argument.

    Parameters
    ----------
    description : str
        One line: what the argument is.
    components : tuple of (str, str)
        ``(name, unit)`` of each element, in storage order (vectors); unit
        ``"-"`` for dimensionless values and ``"0/1"`` for flags.
    jacobian_of : (str, str), optional
        ``(output, input)`` names: the argument is ``d output / d input``.
    """

    description: str
    components: tuple = ()
    jacobian_of: tuple | None = None


def _c(*pairs: str) -> tuple:
    """``_c("r m", "theta rad")`` -> ``(("r", "m"), ("theta", "rad"))``."""
    return tuple(tuple(s.split(" ", 1)) for s in pairs)


EVENT = _c("t s", "x m", "y m", "dx m/s", "dy m/s")
POLAR = _c("r m", "theta rad", "rdot m/s", "thetadot rad/s")
SLIP_P = _c("m kg", "k N/m", "l0 m", "b N*s/m", "g m/s^2", "r_lo m", "r_min m")
#: slipoc.models.running.RunningParams and StrideInputs, in the order of their NAMES.
SLIP_PARAMS = _c("m kg", "k N/m", "l0 m", "b N*s/m", "g m/s^2", "collapse_length m")
SLIP_INPUTS = _c(
    "touchdown_angle rad", "decompression_stiffness N/m", "liftoff_length m", "ground_height m"
)
BSLIP_P = _c(
    "m kg",
    "k N/m",
    "l0 m",
    "b N*s/m",
    "g m/s^2",
    "x_h m",
    "x_f m",
    "c_h 0/1",
    "c_f 0/1",
    "y_td m",
    "l_min m",
)
#: slipoc.models.walking.WalkingParams and StepInputs, in the order of their NAMES.
BSLIP_PARAMS = SLIP_PARAMS
BSLIP_INPUTS = _c("touchdown_angle rad", "stiffness_update N/m")
ACT_P = _c("m kg", "k N/m", "l0 m", "g m/s^2")

_POLAR_NOTE = "theta from the vertical, positive with the foot ahead of the hip"

#: Per model family: argument name -> meaning. The catalog names the family.
UNITS: dict[str, dict[str, Arg]] = {
    "slip": {
        "params": Arg(
            "SLIP model parameters (mass, stiffness, rest length, damping, gravity, "
            "collapse length): slipoc.models.running.RunningParams.vector()",
            SLIP_PARAMS,
        ),
        "inputs": Arg(
            "the stride's inputs (touchdown angle from the vertical, foot ahead positive; "
            "decompression stiffness, bottom to liftoff; commanded liftoff length; ground "
            "height at touchdown): slipoc.models.running.StrideInputs.vector()",
            SLIP_INPUTS,
        ),
        "p": Arg(
            "stance vector of the integrator (mass, stiffness of the current sub-phase, rest "
            "length, damping, gravity, commanded liftoff length, collapse length): "
            "slipoc.models.running.stance_vector(params, liftoff_length)",
            SLIP_P,
        ),
        "k_d": Arg("decompression stiffness, bottom to liftoff", _c("k_d N/m")),
        "xs_td": Arg(f"polar stance state at touchdown, foot at the origin; {_POLAR_NOTE}", POLAR),
        "xs": Arg(f"polar stance state, foot at the origin; {_POLAR_NOTE}", POLAR),
        "xs_dot": Arg(
            "time derivative of the stance state",
            _c("rdot m/s", "thetadot rad/s", "rddot m/s^2", "thetaddot rad/s^2"),
        ),
        "g": Arg(
            "stance event functions (a sign change is an event)",
            _c(
                "bottom=rdot m/s",
                "force_zero N",
                "length=r-r_lo m",
                "height=r*cos(theta) m",
                "collapse=r-r_min m",
                "forward_speed=dx m/s",
            ),
        ),
        "t_b": Arg("time from touchdown to the bottom (maximum compression)", _c("t_b s")),
        "xs_b": Arg("polar state at the bottom", POLAR),
        "t_lo": Arg("time from touchdown to liftoff", _c("t_lo s")),
        "xs_lo": Arg("polar state at liftoff", POLAR),
        "by_force": Arg(
            "1 if liftoff is by leg force zero, 0 by the length r = r_lo", _c("by_force 0/1")
        ),
        "liftoff_found": Arg(
            "1 if the map found a liftoff (else outputs are NaN)", _c("liftoff_found 0/1")
        ),
        "energy_corrected": Arg(
            "1 if the liftoff energy correction was applied", _c("energy_corrected 0/1")
        ),
        "E_damping": Arg("energy dissipated by the damper during stance", _c("E_damping J")),
        "zeta_c": Arg("damping ratio of the compression oscillator", _c("zeta_c -")),
        "zeta_d": Arg("damping ratio of the decompression oscillator", _c("zeta_d -")),
        "apex_height": Arg("height of the starting apex above y = 0", _c("apex_height m")),
        "apex_speed": Arg("horizontal speed at the starting apex", _c("apex_speed m/s")),
        "touchdown_angle": Arg(f"leg angle at touchdown; {_POLAR_NOTE}", _c("touchdown_angle rad")),
        "ground_height": Arg("ground height at touchdown", _c("ground_height m")),
        "touchdown": Arg("event state at touchdown (world frame, start apex at t = x = 0)", EVENT),
        "bottom": Arg("event state at the bottom", EVENT),
        "liftoff": Arg("event state at liftoff", EVENT),
        "apex": Arg("event state at the next apex (dy = 0)", EVENT),
        "foot_x": Arg("horizontal foot position during stance", _c("foot_x m")),
        "gap": Arg("start apex height minus touchdown height (< 0: no touchdown)", _c("gap m")),
        "flags": Arg("map flags", _c("by_force 0/1", "liftoff_found 0/1", "energy_corrected 0/1")),
        "E_lo": Arg("mechanical energy at liftoff, spring included", _c("E_lo J")),
        "E_spring_lo": Arg("spring energy left at liftoff", _c("E_spring_lo J")),
        "zeta": Arg("damping ratios of compression and decompression", _c("zeta_c -", "zeta_d -")),
        "u": Arg("the chosen stride inputs", _c("touchdown_angle rad", "k_d N/m")),
        "apex_next": Arg("next apex", _c("height m", "speed m/s")),
        "A": Arg("Jacobian d apex_next / d apex", jacobian_of=("apex_next", "apex")),
        "B": Arg(
            "Jacobian d apex_next / d (touchdown_angle, decompression_stiffness), the "
            "first two inputs",
            jacobian_of=("apex_next", "inputs"),
        ),
        "A_x": Arg("Jacobian d xs_dot / d xs", jacobian_of=("xs_dot", "xs")),
        "B_p": Arg("Jacobian d xs_dot / d p", jacobian_of=("xs_dot", "p")),
    },
    "bslip": {
        "params": Arg(
            "bipedal SLIP model parameters (mass, stiffness, rest length, damping, gravity, "
            "collapse length): slipoc.models.walking.WalkingParams.vector()",
            BSLIP_PARAMS,
        ),
        "inputs": Arg(
            "the step's inputs (touchdown angle of the swing leg from the vertical, foot "
            "ahead positive, Shahbazi 2017 (56); stiffness from the virtual bottom on, (63)): "
            "slipoc.models.walking.StepInputs.vector()",
            BSLIP_INPUTS,
        ),
        "s": Arg(
            "Cartesian state of the mass, y up from the ground",
            _c("x m", "y m", "dx m/s", "dy m/s"),
        ),
        "p": Arg(
            "bipedal SLIP parameters (mass, stiffness, rest length, damping, gravity, "
            "hind and fore foot x, contact flags, swing-leg touchdown height, collapse "
            "length)",
            BSLIP_P,
        ),
        "s_dot": Arg(
            "time derivative of the state", _c("dx m/s", "dy m/s", "ddx m/s^2", "ddy m/s^2")
        ),
        "g": Arg(
            "walking event functions (a sign change is an event)",
            _c(
                "touchdown=y-y_td m",
                "force_hind N",
                "force_fore N",
                "over_fore=x-x_f m",
                "midpoint m",
                "virtual_bottom m^2/s",
                "height=y m",
                "collapse_hind m",
                "collapse_fore m",
                "forward_speed=dx m/s",
            ),
        ),
    },
    "actuated": {
        "xs": Arg(
            "stance state, Chen 2020 coordinates (theta_s from the horizontal, counter-clockwise)",
            _c("theta_s rad", "thetadot rad/s", "l m", "ldot m/s"),
        ),
        "u": Arg("actuator inputs", _c("u1 m", "u2 N*m")),
        "params": Arg(
            "actuated SLIP parameters: slipoc.models.actuated.ActuatedParams.vector()", ACT_P
        ),
        "p": Arg("actuated SLIP parameters", ACT_P),
        "xs_dot": Arg(
            "time derivative of the stance state",
            _c("thetadot rad/s", "thetaddot rad/s^2", "ldot m/s", "lddot m/s^2"),
        ),
        "xf": Arg(
            "flight state, Chen 2020 coordinates (y forward, z up)",
            _c("y m", "ydot m/s", "z m", "zdot m/s", "theta_s rad"),
        ),
        "w": Arg("swing-leg angular speed", _c("w rad/s")),
        "xf_dot": Arg(
            "time derivative of the flight state",
            _c("ydot m/s", "yddot m/s^2", "zdot m/s", "zddot m/s^2", "thetadot rad/s"),
        ),
    },
}


def table(family: str, overrides: dict | None = None) -> dict[str, Arg]:
    """The family's table with a Function's own ``overrides`` on top."""
    return {**UNITS.get(family, {}), **(overrides or {})}


def unit_of(args: dict[str, Arg], name: str, i: int) -> str:
    """Unit of component ``i`` of argument ``name`` (``"?"`` if undocumented)."""
    a = args.get(name)
    if a is None or i >= len(a.components):
        return "?"
    return a.components[i][1]


def _ratio(num: str, den: str) -> str:
    """Unit of d num / d den, written out rather than simplified (no unit algebra)."""
    if den in ("-", "0/1"):
        return num
    if num == den:
        return "-"
    return f"{num} per {den}"


def describe(args: dict[str, Arg], name: str, shape: tuple[int, int]) -> list[str]:
    """Lines documenting one argument: meaning, layout and per-element units.

    ``args`` is a :func:`table`; the layout is dense, column-major.
    """
    a = args.get(name)
    n1, n2 = shape
    layout = (
        f"{n1} x {n2}, column-major ({n1 * n2} values)"
        if n2 > 1
        else f"{n1} value{'s' if n1 > 1 else ''}"
    )
    lines = [f"{name}: {a.description if a else 'undocumented'} [{layout}]"]
    if a is None:
        return lines
    if a.jacobian_of:
        of, wrt = a.jacobian_of
        for j in range(n2):
            for i in range(n1):
                lines.append(
                    f"  [{j * n1 + i}] d {of}[{i}] / d {wrt}[{j}]  "
                    f"[{_ratio(unit_of(args, of, i), unit_of(args, wrt, j))}]"
                )
    else:
        for k, (cname, unit) in enumerate(a.components):
            lines.append(f"  [{k}] {cname}  [{unit}]")
    return lines
