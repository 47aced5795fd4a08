"""Index constants of the kernel's flat arrays, and the status codes it returns.

Numba reads module-level integers as compile-time constants, so the kernels index their arrays
by these names at no cost.

State vector ``s`` (continuous, integrated by RK4), SI units:

=========  ==========================================================
index      quantity
=========  ==========================================================
0-2        body velocity U, V, W (m/s)
3-5        body rates P, Q, R (rad/s)
6-8        position north, east, down (m), NED at home
9-11       Euler angles roll Φ, pitch Θ, yaw Ψ (rad), 3-2-1
12-15      rotor speeds Ω1..Ω4 (rad/s)
16         charge drawn from the battery since the start (A·s)
17         battery current through the 30 s low-pass filter, I* (A)
18         electrical energy drawn, propulsion + avionics (J)
19         electrical energy drawn by the propulsion alone (J)
=========  ==========================================================
"""

from __future__ import annotations

# --- state -------------------------------------------------------------------------------
S_U, S_V, S_W = 0, 1, 2
S_P, S_Q, S_R = 3, 4, 5
S_X, S_Y, S_Z = 6, 7, 8
S_PHI, S_THETA, S_PSI = 9, 10, 11
S_OMEGA = 12  # four rotor speeds at 12..15
S_CHARGE = 16
S_IFILT = 17
S_ENERGY = 18
S_EPROP = 19
NX = 20

# --- vehicle parameter vector (built by engine.vehicle.VehicleParams.to_array) --------------
V_MASS = 0
V_G = 1
V_IXX, V_IYY, V_IZZ, V_IXY, V_IXZ, V_IYZ = 2, 3, 4, 5, 6, 7
V_JINV = 8  # inverse inertia tensor, row-major, 8..16
V_CT = 17  # thrust constant rho*pi*R^4*k_f (N s^2)
V_CM = 18  # torque constant rho*pi*R^5*k_m (N m s^2)
V_ARM = 19  # rotor offset along each body axis, l/sqrt(2) (m)
V_ZR = 20  # rotor height in body axes (m, negative above the CG)
V_TE = 21  # motor time constant (s)
V_OMEGA_MIN, V_OMEGA_MAX = 22, 23  # rad/s
V_IZP = 24  # rotating inertia per rotor (kg m^2)
V_DV = 25  # viscous loss (N m s)
V_KT = 26  # motor torque constant (N m / A)
V_EFF = 27  # efficiency polynomial a0..a5 in rpm, 27..32
V_EFF_FLOOR = 33
V_P_AVIONICS = 34  # W
V_S_FUS, V_D_FUS, V_CD_FUS = 35, 36, 37  # m^2, m, -
V_CL_FUS, V_CM_FUS, V_CN_FUS = 38, 39, 40
V_RHO = 41
V_E0, V_KPOL, V_QAH, V_AEXP, V_BEXP, V_RBAT = 42, 43, 44, 45, 46, 47
V_TAU_IFILT = 48  # s
V_CUTOFF_V = 49
V_IT0_AH = 50  # charge already drawn at the start, (1 - SOC0) Q (A h)
V_CORR_VMAX = 51  # upper end of the forward-flight correction fits (m/s)
V_CORR_ON = 52  # 1: apply dT, dM, dX; 0: hover-only rotor model
V_REGEN = 53  # 1: a decelerating rotor may return power; 0: propulsion power >= 0
V_OMEGA_HOVER = 54  # trim rotor speed (rad/s)
V_BATT_ENDS = 55  # 1: the battery ends a flight (cut-off, empty, power); 0: fly on past it
V_V0_FLOOR = 56  # lowest no-load voltage of the pack model (V); -1e300 where the battery ends it
# Reciprocals of V_MASS, V_TE, V_KT, computed once per run rather than in each of the four
# derivative evaluations of a step (a division costs several multiplications; 1/x is the same
# correctly rounded number wherever it is computed, so the results do not move).
V_INV_MASS, V_INV_TE, V_INV_KT = 57, 58, 59
NV = 60

# --- autopilot gain table: one row per PID channel ------------------------------------------
C_X, C_Y, C_U, C_V, C_PHI, C_THETA, C_P, C_Q, C_PSI, C_R, C_Z, C_W = range(12)
NCHAN = 12
G_KP, G_KI, G_KD, G_LO, G_HI, G_N = range(6)  # gains, output limits, derivative filter (rad/s)
NG = 6
# PID memory per channel: integrator, previous error, filtered derivative
M_INT, M_PREV, M_DER = 0, 1, 2
NM = 3

# --- route columns (engine.mission.ROUTE_COLUMNS) --------------------------------------------
R_X, R_Y, R_Z, R_SPEED, R_HOLD, R_KIND, R_SRC, R_T = range(8)
NR = 8

# --- output columns, one row per output sample -----------------------------------------------
OUT_COLUMNS = (
    "time_s",
    "x_m", "y_m", "z_m",
    "vn_m_s", "ve_m_s", "vd_m_s",
    "u_m_s", "v_m_s", "w_m_s",
    "roll_rad", "pitch_rad", "yaw_rad",
    "p_rad_s", "q_rad_s", "r_rad_s",
    "omega1_rad_s", "omega2_rad_s", "omega3_rad_s", "omega4_rad_s",
    "airspeed_m_s",
    "wind_n_m_s", "wind_e_m_s", "wind_d_m_s",
    "thrust_n",
    "propulsion_power_w", "avionics_power_w",
    "battery_voltage_v", "battery_current_a",
    "motor1_current_a", "motor2_current_a", "motor3_current_a", "motor4_current_a",
    "soc_pct", "energy_j",
    "leg",
)  # fmt: skip
(
    O_T, O_X, O_Y, O_Z, O_VN, O_VE, O_VD, O_U, O_V, O_W, O_PHI, O_THETA, O_PSI,
    O_P, O_Q, O_R, O_OM1, O_OM2, O_OM3, O_OM4, O_AIRSPEED, O_WN, O_WE, O_WD, O_THRUST,
    O_PPROP, O_PAV, O_UBAT, O_IBAT, O_I1, O_I2, O_I3, O_I4, O_SOC, O_ENERGY, O_LEG,
) = range(len(OUT_COLUMNS))  # fmt: skip
NOUT = len(OUT_COLUMNS)

# --- auxiliary values the derivative function reports --------------------------------------
A_AIRSPEED, A_THRUST, A_PPROP, A_UBAT, A_IBAT, A_I1 = 0, 1, 2, 3, 4, 5  # A_I1..A_I1+3
A_BATT_FAIL = 9  # 0 ok, 1 capacity exhausted, 2 power beyond the pack's maximum
NA = 10

# --- control array shared with the caller (progress, cancel) ---------------------------------
K_CANCEL = 0  # the caller sets it non-zero to stop every run; runs write their time at 1 + run
#: Steps between two progress writes (and cancel checks) of a run.
K_EVERY = 1024

# --- summary the kernel writes ----------------------------------------------------------------
(
    Y_STATUS, Y_REASON, Y_T_END, Y_N_OUT, Y_ENERGY, Y_EPROP, Y_CHARGE, Y_VMIN, Y_IMAX,
    Y_EVENT_T, Y_EVENT_X, Y_EVENT_Y, Y_EVENT_Z, Y_LEG, Y_T_CLAMPED, Y_AIRSPEED_MAX, Y_STEPS,
    Y_T_CUTOFF, Y_T_EMPTY,
) = range(19)  # fmt: skip
#: ``Y_T_CUTOFF`` / ``Y_T_EMPTY``: time (s) the terminal voltage first fell to the cut-off /
#: the charge was first exhausted; -1 if never.
NY = 19


# How a run ended (``summary[Y_STATUS]``; ``engine.results.Outcome`` names them for the app):
# completed (route flown, landed), battery depleted, diverged (non-finite state, attitude beyond
# 80°, or a crash into the ground), time limit, cancelled (through the control array). Plain
# integers: numba unifies them with -1 "not ended" in tuples.
ST_COMPLETED, ST_DEPLETED, ST_DIVERGED, ST_TIME_LIMIT, ST_CANCELLED = 0, 1, 2, 3, 4
# Why a run stopped early (``summary[Y_REASON]``): none, state of charge at 0 %, terminal voltage
# at the cut-off, power beyond the pack's maximum, a non-finite state, roll or pitch beyond 80°,
# the ground hit away from the landing point.
RS_NONE, RS_SOC, RS_CUTOFF, RS_POWER, RS_NON_FINITE, RS_ATTITUDE, RS_GROUND = range(7)
