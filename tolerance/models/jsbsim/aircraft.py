"""One vehicle of a batch written as a JSBSim aircraft (docs/jsbsim.md has the mapping).

JSBSim's structural frame is X aft, Y right, Z up, in inches; its body frame X forward, Y right,
Z down. The aerodynamic reference point (AERORP) is the centreline point where our coefficients
act, at the structural origin; the c.g. is displaced from it by (0, dY, dZ) body, i.e.
(0, 12 dY, -12 dZ) in, so that JSBSim moves the forces to the c.g. itself (M = M_rp + r x F).
The aerodynamics repeat the 6-DOF's (tolerance.physics.sixdof_equations): velocity at the
reference point, the total-angle incidences along its cross-flow, q and Mach from its speed.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from tolerance.models.batch import AERO_COEFFICIENTS, Batch, body_inertia

IN_PER_FT = 12.0
# Mass is given to JSBSim as a weight in lb; it divides by its own slug-to-lb constant.
JSBSIM_LB_PER_SLUG = 32.174049
FLAT_EARTH_RADIUS_FT = 1.0e12  # a flat earth as a sphere this large (docs/jsbsim.md: residual)
NAME = "vehicle"


def _num(x: float) -> str:
    return repr(float(x))


def _sub(parent: ET.Element, tag: str, text: float | str | None = None, **attrs) -> ET.Element:
    node = ET.SubElement(parent, tag, attrs)
    if text is not None:
        node.text = text if isinstance(text, str) else _num(text)
    return node


def _location(parent: ET.Element, name: str, x: float, y: float, z: float) -> None:
    node = _sub(parent, "location", name=name, unit="IN")
    for tag, value in zip("xyz", (x, y, z)):
        _sub(node, tag, value)


def _expr(parent: ET.Element, term) -> None:
    """A JSBSim function term: a property name (str), a number, or (operator, *terms)."""
    if isinstance(term, str):
        _sub(parent, "property", term)
    elif isinstance(term, tuple):
        node = _sub(parent, term[0])
        for t in term[1:]:
            _expr(node, t)
    elif isinstance(term, ET.Element):
        parent.append(term)
    else:
        _sub(parent, "value", float(term))


def _function(parent: ET.Element, name: str, term) -> None:
    _expr(_sub(parent, "function", name=name), term)


def _mach_table(mach: list[float], values: list[float]):
    """A coefficient against tolerance/mach: a JSBSim table (linear, held past the ends, as
    tolerance.physics.aero), or its value for a one-row table."""
    if len(mach) == 1:
        return values[0]
    table = ET.Element("table")
    _sub(table, "independentVar", "tolerance/mach", lookup="row")
    _sub(table, "tableData", "\n" + "\n".join(f"{_num(m)} {_num(v)}" for m, v in zip(mach, values)) + "\n")
    return table


def aircraft_xml(batch: Batch, i: int) -> str:
    """The JSBSim aircraft file of vehicle i of the batch."""
    col = {k: float(v[i]) for k, v in batch.columns.items()}
    config = batch.config
    dy, dz = col["asymmetry.cg_offset_y_ft"], col["asymmetry.cg_offset_z_ft"]
    roll, pitch, yaw, pxy, pxz = (float(a[i]) for a in body_inertia(batch))
    root = ET.Element("fdm_config", name=NAME, version="2.0", release="PRODUCTION")
    header = _sub(root, "fileheader")
    _sub(header, "author", "tolerance")
    _sub(header, "description", f"{config.name}: written by tolerance.models.jsbsim")

    # Planet: a non-rotating sphere with inverse-square gravity g0 (R / r)^2.
    earth = config.earth
    radius = col["earth.radius_ft"] if earth.model == "spherical" else FLAT_EARTH_RADIUS_FT
    planet = _sub(root, "planet", name="tolerance")
    _sub(planet, "semimajor_axis", radius, unit="FT")
    _sub(planet, "semiminor_axis", radius, unit="FT")
    _sub(planet, "rotation_rate", 0.0, unit="RAD/SEC")
    _sub(planet, "GM", col["earth.gravity_ft_s2"] * radius * radius, unit="FT3/SEC2")
    _sub(planet, "J2", 0.0)

    metrics = _sub(root, "metrics")
    _sub(metrics, "wingarea", col["mass.reference_area_ft2"], unit="FT2")
    _sub(metrics, "wingspan", col["mass.reference_length_ft"], unit="FT")
    _sub(metrics, "chord", col["mass.reference_length_ft"], unit="FT")
    _location(metrics, "AERORP", 0.0, 0.0, 0.0)

    # Products of inertia in the structural frame (x, z reversed from body axes), JSBSim's
    # unnegated convention: ixy = sum(m x y) there = -I_xy (body), ixz = +I_xz, iyz = 0.
    balance = _sub(root, "mass_balance", negated_crossproduct_inertia="false")
    _sub(balance, "ixx", roll, unit="SLUG*FT2")
    _sub(balance, "iyy", pitch, unit="SLUG*FT2")
    _sub(balance, "izz", yaw, unit="SLUG*FT2")
    _sub(balance, "ixy", -pxy, unit="SLUG*FT2")
    _sub(balance, "ixz", pxz, unit="SLUG*FT2")
    _sub(balance, "iyz", 0.0, unit="SLUG*FT2")
    _sub(balance, "emptywt", col["mass.mass_slug"] * JSBSIM_LB_PER_SLUG, unit="LBS")
    _location(balance, "CG", 0.0, IN_PER_FT * dy, -IN_PER_FT * dz)
    _sub(root, "ground_reactions")
    _sub(root, "propulsion")

    aero = _sub(root, "aerodynamics")
    p, q, r = "velocities/p-aero-rad_sec", "velocities/q-aero-rad_sec", "velocities/r-aero-rad_sec"
    # Velocity at the reference point: v_cg + omega x (r_rp - r_cg), r_rp - r_cg = (0, -dY, -dZ).
    _function(aero, "tolerance/u-fps", ("sum", "velocities/u-aero-fps", ("product", r, dy), ("product", q, -dz)))
    _function(aero, "tolerance/v-fps", ("sum", "velocities/v-aero-fps", ("product", p, dz)))
    _function(aero, "tolerance/w-fps", ("sum", "velocities/w-aero-fps", ("product", p, -dy)))
    u, v, w = "tolerance/u-fps", "tolerance/v-fps", "tolerance/w-fps"
    _function(aero, "tolerance/vt-fps", ("sqrt", ("sum", ("product", u, u), ("product", v, v), ("product", w, w))))
    # Total-angle incidences along the cross-flow (v, w): atan2(|v, w|, u) / |v, w| scales both;
    # the 1e-200 under the root gives the limit 1/u at no cross-flow and changes nothing else.
    cross = ("sqrt", ("sum", ("product", v, v), ("product", w, w), 1e-200))
    _function(aero, "tolerance/incidence-per-fps", ("quotient", ("atan2", cross, u), cross))
    _function(aero, "tolerance/alpha-rad", ("product", "tolerance/incidence-per-fps", w))
    _function(aero, "tolerance/beta-rad", ("product", "tolerance/incidence-per-fps", v))
    if config.atmosphere.model == "us1976":
        density = "atmosphere/rho-slugs_ft3"
    else:  # rho_sl exp(-h / H), at this frame's altitude (see docs/jsbsim.md for why not the override)
        density = ("product", col["atmosphere.sea_level_density_slug_ft3"],
                   ("exp", ("quotient", "position/h-sl-ft", -col["atmosphere.scale_height_ft"])))  # fmt: skip
    _function(aero, "tolerance/rho-slugs_ft3", density)
    vt = "tolerance/vt-fps"
    _function(aero, "tolerance/qbar-psf", ("product", 0.5, "tolerance/rho-slugs_ft3", vt, vt))
    _function(aero, "tolerance/mach", ("quotient", vt, "atmosphere/a-fps"))
    _function(aero, "tolerance/rate-s", ("quotient", "metrics/cbarw-ft", ("product", 2.0, vt)))  # d / 2V
    mach = [row.mach for row in config.aero.table]
    for name, field in AERO_COEFFICIENTS.items():
        values = [col[f"aero.table.{k}.{field}"] for k in range(len(mach))]
        _function(aero, f"tolerance/{name}", _mach_table(mach, values))
    qs = ("product", "tolerance/qbar-psf", "metrics/Sw-sqft")
    qsd = ("product", "tolerance/qbar-psf", "metrics/Sw-sqft", "metrics/cbarw-ft")
    alpha, beta, rate = "tolerance/alpha-rad", "tolerance/beta-rad", "tolerance/rate-s"
    # Forces and moments at the reference point: X = -C_A qS, Y = -C_Na beta qS, Z = -C_Na alpha qS;
    # JSBSim's AXIAL is -X, SIDE +Y, NORMAL -Z.
    axes = {
        "AXIAL": ("product", qs, "tolerance/ca"),
        "SIDE": ("product", qs, "tolerance/cna", beta, -1.0),
        "NORMAL": ("product", qs, "tolerance/cna", alpha),
        "ROLL": ("sum", ("product", qsd, "tolerance/clp", p, rate), ("product", qsd, "tolerance/cl0")),
        "PITCH": ("product", qsd, ("sum", col["asymmetry.cm0"], ("product", "tolerance/cma", alpha),
                                   ("product", "tolerance/cmq", q, rate))),
        "YAW": ("product", qsd, ("sum", col["asymmetry.cn0"], ("product", "tolerance/cma", beta, -1.0),
                                 ("product", "tolerance/cmq", r, rate))),
    }  # fmt: skip
    for axis, term in axes.items():
        _function(_sub(aero, "axis", name=axis), f"tolerance/force-moment/{axis.lower()}", term)
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
