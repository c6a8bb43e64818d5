# JSBSim stepped by alight: one JSON request a line on stdin, one JSON answer a line on stdout.
# alight owns the clock: JSBSim runs only when asked, so a flight is repeatable to the bit.
#
#   {"op": "start", "aircraft", "lat_deg", "lon_deg", "height_m", "terrain_m", "psi_deg",
#    "airspeed_mps", "gamma_deg", "wind_ned_mps": [n, e, d], "turbulence": {"w20_mps",
#    "severity"} | null, "seed", "dt_s"}
#       -> {"trim": {"elevator_rad", "aileron_rad", "rudder_rad", "throttle", "alpha_rad"},
#           "state": STATE}
#   {"op": "step", "controls": [elevator_rad, aileron_rad, rudder_rad, throttle], "steps": n}
#       -> {"state": STATE}
#   STATE: {"t_s", "lat_deg", "lon_deg", "height_m", "phi", "theta", "psi" (rad, against the
#           local NED), "uvw_mps", "pqr_rps", "airspeed_mps", "alpha_rad", "on_ground" (a
#           wheel's weight on it)}
#   any failure -> {"error": "..."} and the bridge exits.
#
# Surfaces: alight's radians with alight's signs (positive elevator trailing edge down, positive
# aileron rolls right, positive rudder yaws left), which are JSBSim's c172 signs; each command is
# turned into JSBSim's normalised command by the surface's own range on that side.
import json
import math
import os
import sys

FT = 0.3048

# JSBSim's own messages go to fd 1: the protocol keeps a copy of stdout and fd 1 becomes stderr
PROTOCOL = os.fdopen(os.dup(1), "w")
os.dup2(2, 1)


def answer(obj):
    PROTOCOL.write(json.dumps(obj) + "\n")
    PROTOCOL.flush()


def fail(why):
    answer({"error": why})
    sys.exit(1)


try:
    import jsbsim
except ImportError as e:
    fail(f"the Python package jsbsim is missing ({e}): pip install jsbsim==1.3.3")

SURFACES = {
    # command property, position property
    "elevator": ("fcs/elevator-cmd-norm", "fcs/elevator-pos-rad"),
    "aileron": ("fcs/aileron-cmd-norm", "fcs/left-aileron-pos-rad"),
    "rudder": ("fcs/rudder-cmd-norm", "fcs/rudder-pos-rad"),
}


def surface_range(fdm, name):
    """Each surface's deflection at a full command either way, radians (measured, not read from
    the file, so that any aircraft's FCS is taken as it is)."""
    cmd, pos = SURFACES[name]
    out = []
    for c in (1.0, -1.0):
        fdm[cmd] = c
        fdm.run()
        out.append(abs(fdm[pos]))
    fdm[cmd] = 0.0
    return out


def wheels(fdm):
    """The weight-on-wheels properties of the aircraft's gear (its other contact points, the
    structure's, have none)."""
    pm = fdm.get_property_manager()
    units = (f"gear/unit[{i}]/WOW" for i in range(int(fdm["gear/num-units"])))
    return [w for w in units if pm.hasNode(w)]


def state(fdm):
    return {
        "t_s": fdm["simulation/sim-time-sec"],
        "lat_deg": fdm["position/lat-geod-deg"],
        "lon_deg": fdm["position/long-gc-deg"],
        "height_m": fdm["position/geod-alt-ft"] * FT,
        "phi": fdm["attitude/phi-rad"],
        "theta": fdm["attitude/theta-rad"],
        "psi": fdm["attitude/psi-rad"],
        "uvw_mps": [fdm["velocities/u-fps"] * FT, fdm["velocities/v-fps"] * FT,
                    fdm["velocities/w-fps"] * FT],
        "pqr_rps": [fdm["velocities/p-rad_sec"], fdm["velocities/q-rad_sec"],
                    fdm["velocities/r-rad_sec"]],
        "airspeed_mps": fdm["velocities/vt-fps"] * FT,
        "alpha_rad": fdm["aero/alpha-rad"],
        "on_ground": any(fdm[w] > 0 for w in wheels(fdm)),
    }


def start(req):
    fdm = jsbsim.FGFDMExec(None)
    fdm.set_debug_level(0)
    if not fdm.load_model(req["aircraft"]):
        fail(f"JSBSim has no aircraft {req['aircraft']!r}")
    fdm.set_dt(req["dt_s"])
    fdm["position/terrain-elevation-asl-ft"] = req["terrain_m"] / FT
    fdm["ic/terrain-elevation-ft"] = req["terrain_m"] / FT
    fdm["ic/lat-geod-deg"] = req["lat_deg"]
    fdm["ic/long-gc-deg"] = req["lon_deg"]
    fdm["ic/h-sl-ft"] = req["height_m"] / FT
    fdm["ic/vt-fps"] = req["airspeed_mps"] / FT
    fdm["ic/gamma-deg"] = req["gamma_deg"]
    fdm["ic/psi-true-deg"] = req["psi_deg"]
    fdm["propulsion/set-running"] = -1
    if not fdm.run_ic():
        fail("JSBSim refused the initial conditions")
    fdm["fcs/mixture-cmd-norm"] = 1.0
    fdm["gear/gear-cmd-norm"] = 1.0
    ranges = {k: surface_range(fdm, k) for k in SURFACES}
    # measuring the ranges ran the model: back to the initial conditions
    if not fdm.run_ic():
        fail("JSBSim refused the initial conditions")
    # trimmed in still air (JSBSim's trim does not converge in a crosswind); the wind then
    # blows from the first step, and the autopilot takes the aircraft through its weathervaning
    try:
        fdm["simulation/do_simple_trim"] = 1
    except Exception as e:  # JSBSim's TrimFailureError
        fail(f"JSBSim cannot trim the {req['aircraft']} at {req['airspeed_mps']} m/s on a "
             f"{req['gamma_deg']} deg path: {e}")
    # the trim's pitch-trim command folded into the elevator command, so that alight's one
    # elevator is all of it
    fdm["fcs/elevator-cmd-norm"] = fdm["fcs/elevator-cmd-norm"] + fdm["fcs/pitch-trim-cmd-norm"]
    fdm["fcs/pitch-trim-cmd-norm"] = 0.0
    n, e, d = req["wind_ned_mps"]
    fdm["atmosphere/wind-north-fps"] = n / FT
    fdm["atmosphere/wind-east-fps"] = e / FT
    fdm["atmosphere/wind-down-fps"] = d / FT
    fdm["simulation/randomseed"] = int(req["seed"]) % 2**31
    turb = req.get("turbulence")
    if turb:
        # MIL-F-8785C (Dryden form) low-altitude turbulence, set by the wind at 20 ft
        fdm["atmosphere/turb-type"] = 3
        fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = turb["w20_mps"] / FT
        fdm["atmosphere/turbulence/milspec/severity"] = turb["severity"]
    trim = {k + "_rad": fdm[SURFACES[k][1]] for k in SURFACES}
    trim["throttle"] = fdm["fcs/throttle-cmd-norm"]
    trim["alpha_rad"] = fdm["aero/alpha-rad"]
    return fdm, ranges, {"trim": trim, "state": state(fdm)}


def step(fdm, ranges, req):
    controls = req["controls"]
    if len(controls) != 4 or not all(math.isfinite(c) for c in controls):
        fail(f"controls must be four finite numbers, not {controls}")
    for (name, (cmd, _)), rad in zip(SURFACES.items(), controls[:3]):
        up, down = ranges[name]
        full = up if rad >= 0 else down
        fdm[cmd] = max(-1.0, min(1.0, rad / full)) if full > 0 else 0.0
    fdm["fcs/throttle-cmd-norm"] = max(0.0, min(1.0, controls[3]))
    for _ in range(int(req["steps"])):
        if not fdm.run():
            fail("JSBSim stopped")
    return {"state": state(fdm)}


def main():
    fdm = None
    ranges = None
    for line in sys.stdin:
        try:
            req = json.loads(line)
            if req["op"] == "start":
                fdm, ranges, reply = start(req)
            elif req["op"] == "step" and fdm is not None:
                reply = step(fdm, ranges, req)
            else:
                fail(f"unexpected request {req.get('op')!r}")
        except (KeyError, TypeError, ValueError) as e:
            fail(f"bad request ({e!r}): {line.strip()[:200]}")
        answer(reply)


main()
