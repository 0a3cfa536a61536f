# Copyright 2026 The tdirb_ros authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Derived geometry and the slice grid of the model (docs/model.md), in the core's units.

Units inside the core are N, mm, rad, MPa (N/mm^2), because bearing formulas are customarily
written so; :mod:`tdirb_ros.core.units` is the one place that converts to and from SI.

Array axes are fixed once for the whole core: rollers are flattened row-major as
``(row, roller)`` -> index ``row * Z + j`` (``n = rows x Z`` rollers), slices are the last axis
(``n_s``). Row 0 is the paper's row M = 1 (it carries +Fz in the 'X' arrangement).
In-plane vectors are ``(r, z, rot)`` (docs/model.md, Frames): ``rot`` is a small rotation about
e_psi that turns e_z towards e_r.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

from .config import BearingConfig
from .units import M_TO_MM, N_PER_M15_TO_N_PER_MM15, PA_TO_MPA

# Palmgren/Harris line-contact constant for one contact, delta = 3.84e-5 Q^0.9 / l^0.8 (mm, N):
# K1 = (3.84e-5)^(-10/9) N/mm^(10/9)  (model.md Contact).
K1_PALMGREN = 3.84e-5 ** (-10.0 / 9.0)
# ISO/TS 16281: 35948 l^(8/9) for inner + outer in series; split into two equal contacts in
# series, K1 = 35948 * 2^(10/9)  (model.md Contact).
K1_ISO = 35948.0 * 2.0 ** (10.0 / 9.0)
# ISO/TS 16281 eq. (44): the crown factor of rollers longer than 2.5 D_we (the standard's
# text; a shorter roller, as the paper's, uses crown_factor).
LONG_ROLLER_CROWN = 0.0005


def _jdot(p_r, p_z, n_r, n_z):
    """In-plane moment arm J(p) . n with J(a_r, a_z) = (a_z, -a_r)  (S-1)."""
    return p_z * n_r - p_r * n_z


@dataclass(frozen=True)
class Geometry:
    """
    Everything the solver needs that depends only on the bearing, precomputed once.

    Scalars are in mm / rad / N / MPa. Per-roller arrays have a leading axis of
    ``n = rows x Z``.
    """

    n_rollers: int              # Z, per row
    n_rows: int                 # 1 or 2
    n_slices: int               # n_s
    alpha_i: float              # inner raceway angle, rad
    alpha_o: float              # outer raceway angle, rad
    alpha_m: float              # roller-axis angle (alpha_i + alpha_o)/2, rad   (S-2)
    epsilon: float              # roller half angle, rad
    l_we: float                 # effective length, mm
    d_m: float                  # mean roller diameter D_m = D_we, mm
    roller_length: float        # L_r, mm
    r_im: float                 # inner raceway radius at mid contact, mm
    h_d: float                  # axis-to-generatrix distance (D_m/2) cos eps, mm
    r_c: float                  # pitch radius (roller centre), mm
    r_om: float                 # outer raceway radius at mid contact, mm
    row_z: NDArray[np.float64]  # axial position of each row's roller centres, mm, (rows,)
    apex_distance: float        # r_C / sin alpha_m, mm
    e_star: float               # E / (2 (1 - nu^2)), MPa
    c_slice: float              # c = K1 l_we^(-1/9), N/mm^(19/9)             (S-6)
    dl: float                   # slice width, mm
    s_k: NDArray[np.float64]    # slice centres along the generatrix, mm, (n_s,)
    h_k: NDArray[np.float64]    # crown drop, mm, (n_s,)                        (S-7)
    roller_end_radius: float    # R_s, mm
    flange_height: float        # h_f, mm
    mu0: float                  # flange force angle to the roller axis, rad
    c_f: float                  # flange constant, N/mm^1.5                     (S-8)
    mu: float                   # raceway friction coefficient                  (S-9)
    friction_mobilisation: float  # Q_m of the light-load friction mobilisation, N (0 = off)
    light_load: float             # bearing load F_ref below which it applies, N
    clearance: float            # g, mm
    flange_gap: float           # gap_f, mm
    # per roller (n = rows x Z)
    psi: NDArray[np.float64]        # azimuth, rad, (n,)
    sign: NDArray[np.float64]       # row sign s_M, (n,)
    n_i: NDArray[np.float64]        # inner raceway normal (r, z), (n, 2)          (S-3)
    n_o: NDArray[np.float64]        # outer raceway normal (r, z), (n, 2)
    b_f: NDArray[np.float64]        # flange vector (n_f,r, n_f,z, a_f), (n, 3)    (S-11)
    f_i: NDArray[np.float64]        # unit inner friction wrench, (n, 3)           (S-12)
    f_o: NDArray[np.float64]        # unit outer friction wrench, (n, 3)
    t_matrix: NDArray[np.float64]   # T: ring displacement -> motion at C, (n, 3, 5)  (S-10)
    r_eq_i: NDArray[np.float64]     # equivalent radius, inner contact, mm, (2, n_s)
    r_eq_o: NDArray[np.float64]     # equivalent radius, outer contact, mm, (2, n_s)
    k_reg: NDArray[np.float64]      # vanishing regularisation (N/mm, N/mm, N mm), (3,)

    @property
    def n_total(self) -> int:
        """Return the number of rollers of all rows, rows x Z."""
        return self.n_rows * self.n_rollers


def build_geometry(cfg: BearingConfig) -> Geometry:
    """
    Derive the model geometry from a validated :class:`BearingConfig` (S-2..S-5).

    Parameters
    ----------
    cfg : BearingConfig
        The bearing, in SI units.

    Returns
    -------
    Geometry
        Precomputed arrays in N / mm / rad / MPa.

    """
    z = cfg.rollers_per_row
    ns = cfg.slices
    a_i = math.radians(cfg.inner_raceway_angle_deg)
    a_o = math.radians(cfg.outer_raceway_angle_deg)
    eps = math.radians(cfg.roller_half_angle_deg)
    a_m = 0.5 * (a_i + a_o)                                           # S-2
    l_we = cfg.effective_roller_length_m * M_TO_MM
    d_max = cfg.roller_large_diameter_m * M_TO_MM
    d_min = cfg.roller_small_diameter_m * M_TO_MM
    d_m = 0.5 * (d_max + d_min)
    cylinder = cfg.bearing_type == 'crb'
    roller_length = l_we if cylinder else (d_max - d_min) / (2.0 * math.tan(eps))
    r_im = 0.25 * (cfg.inner_contact_large_diameter_m + cfg.inner_contact_small_diameter_m) \
        * M_TO_MM
    h_d = 0.5 * d_m * math.cos(eps)
    r_c = r_im + h_d * math.cos(a_i)
    r_om = r_c + h_d * math.cos(a_o)
    apex = math.inf if cylinder else r_c / math.sin(a_m)
    e_mod = cfg.youngs_modulus_pa * PA_TO_MPA
    nu = cfg.poisson_ratio
    e_star = e_mod / (2.0 * (1.0 - nu * nu))

    k1 = K1_PALMGREN if cfg.stiffness_law == 'palmgren' else K1_ISO
    c_slice = k1 * l_we ** (-1.0 / 9.0)                               # S-6 (not Delta l!)
    dl = l_we / ns
    s_k = -0.5 * l_we + (np.arange(ns) + 0.5) * dl                    # S-4
    h_k = _crown_drop(cfg, s_k, l_we, d_m, e_mod, e_star, r_c, h_d, a_i, eps)

    r_s = (cfg.roller_end_radius_m * M_TO_MM if cfg.roller_end_radius_m is not None
           else 0.9 * (apex + 0.5 * roller_length))                  # model.md Geometry
    h_f = cfg.flange_contact_height_m * M_TO_MM
    mu0 = math.asin(h_f / r_s)
    c_f = (cfg.flange_contact_constant * N_PER_M15_TO_N_PER_MM15
           if cfg.flange_contact_constant is not None
           else 4.0 / 3.0 * e_star * math.sqrt(r_s))                  # sphere on flat
    if cylinder:
        c_f = 0.0                                # no rib (NU/N types): never any flange load

    signs = (1.0, -1.0) if cfg.arrangement == 'X' else (-1.0, 1.0)   # model.md Frames
    signs = signs[:cfg.rows]                 # a single row is the paper's row 1 (carries +Fz)
    if cylinder:
        signs = (-1.0,) * cfg.rows               # s_k then grows towards +z
    z_rows = tuple(z_m * M_TO_MM for z_m in cfg.row_positions_m)
    psi_row = cfg.first_roller_azimuth_rad + 2.0 * math.pi * np.arange(z) / z
    psi = np.tile(psi_row, cfg.rows)
    sign = np.repeat(signs, z)
    z_c = np.repeat(z_rows, z)

    def per_row(fn):
        return np.repeat(np.array([fn(s) for s in signs]), z, axis=0)

    n_i = per_row(lambda s: (math.cos(a_i), s * math.sin(a_i)))        # S-3
    n_o = per_row(lambda s: (math.cos(a_o), s * math.sin(a_o)))
    t_i = per_row(lambda s: (math.sin(a_i), -s * math.cos(a_i)))
    t_o = per_row(lambda s: (math.sin(a_o), -s * math.cos(a_o)))
    e_xi = per_row(lambda s: (math.cos(a_m), s * math.sin(a_m)))      # model.md Frames
    e_zeta = per_row(lambda s: (math.sin(a_m), -s * math.cos(a_m)))

    n_f = math.sin(mu0) * e_xi - math.cos(mu0) * e_zeta               # S-5
    p_f = 0.5 * roller_length * e_zeta - h_f * e_xi
    a_f = _jdot(p_f[:, 0], p_f[:, 1], n_f[:, 0], n_f[:, 1])
    b_f = np.column_stack([n_f, a_f])
    f_i = np.column_stack([-t_i, sign * h_d])                         # S-12
    f_o = np.column_stack([t_o, sign * h_d])

    cos_p, sin_p = np.cos(psi), np.sin(psi)
    t_matrix = np.zeros((cfg.rows * z, 3, 5))                         # S-10
    t_matrix[:, 0, 0] = cos_p
    t_matrix[:, 0, 1] = sin_p
    t_matrix[:, 0, 3] = -z_c * sin_p
    t_matrix[:, 0, 4] = z_c * cos_p
    t_matrix[:, 1, 2] = 1.0
    t_matrix[:, 1, 3] = r_c * sin_p
    t_matrix[:, 1, 4] = -r_c * cos_p
    t_matrix[:, 2, 3] = -sin_p
    t_matrix[:, 2, 4] = cos_p

    # Radii of curvature normal to the generatrix, for Hertz pressure only (model.md Geometry).
    d_k = d_m + 2.0 * s_k * math.tan(eps)
    r_roller = d_k / (2.0 * math.cos(eps))
    r_eq_i = np.empty((cfg.rows, ns))
    r_eq_o = np.empty((cfg.rows, ns))
    for row, s in enumerate(signs):
        # radial coordinate of the contact points P_ik, P_ok (S-4): r_C + (P - C)_r
        r_pi = r_c - h_d * math.cos(a_i) + s_k * math.sin(a_i)
        r_po = r_c + h_d * math.cos(a_o) + s_k * math.sin(a_o)
        r_eq_i[row] = 1.0 / (1.0 / r_roller + math.cos(a_i) / r_pi)
        r_eq_o[row] = 1.0 / (1.0 / r_roller - math.cos(a_o) / r_po)

    k_reg = np.array([1e-3, 1e-3, 1e-3 * (0.5 * l_we) ** 2])         # model.md Equilibrium

    geometry = Geometry(
        n_rollers=z, n_rows=cfg.rows, n_slices=ns, alpha_i=a_i, alpha_o=a_o, alpha_m=a_m,
        epsilon=eps,
        l_we=l_we, d_m=d_m, roller_length=roller_length, r_im=r_im, h_d=h_d, r_c=r_c,
        r_om=r_om, row_z=np.array(z_rows), apex_distance=apex, e_star=e_star, c_slice=c_slice,
        dl=dl, s_k=s_k, h_k=h_k, roller_end_radius=r_s, flange_height=h_f, mu0=mu0, c_f=c_f,
        mu=cfg.friction_coefficient, friction_mobilisation=cfg.friction_mobilisation_load_n,
        light_load=cfg.light_load_n,
        clearance=(0.25 * cfg.diametral_clearance_m if cfg.diametral_clearance_m is not None
                   else cfg.raceway_clearance_m) * M_TO_MM,       # crb: s_d/4 per contact
        flange_gap=cfg.flange_gap_m * M_TO_MM, psi=psi, sign=sign, n_i=n_i, n_o=n_o,
        b_f=b_f, f_i=f_i, f_o=f_o, t_matrix=t_matrix, r_eq_i=r_eq_i, r_eq_o=r_eq_o,
        k_reg=k_reg)
    if cfg.axial_end_play_m is not None:      # a pair's end play e_a, as the contact play
        geometry = dataclasses.replace(geometry, clearance=0.5 * end_play_rate(geometry)
                                       * cfg.axial_end_play_m * M_TO_MM)
    return geometry


def _crown_drop(cfg, s_k, l_we, d_we, e_mod, e_star, r_c, h_d, a_i, eps):
    """Crown drop h(s_k) in mm, the same at the inner and the outer contact (S-7)."""
    if cfg.crown_profile in ('flat', 'none'):
        return np.zeros_like(s_k)
    if cfg.crown_profile == 'table':             # linear between the points (config checks)
        points = np.array(cfg.crown_table) * M_TO_MM
        return np.interp(s_k, points[:, 0], points[:, 1])
    x = 2.0 * s_k / l_we
    if cfg.crown_profile == 'iso_log':
        straight = max(l_we - 2.5 * d_we, 0.0)
        if straight > 0.0:
            # ISO/TS 16281 eq. (44), long rollers: a straight centre part and 0.0005 D_we.
            x = np.clip((np.abs(s_k) - 0.5 * straight) / (1.25 * d_we), 0.0, None)
            return LONG_ROLLER_CROWN * d_we * np.log(1.0 / (1.0 - x * x))
        return cfg.crown_factor * d_we * np.log(1.0 / (1.0 - x * x))
    q_d = cfg.crown_design_load_n                        # N
    a_coef = 2.0 * q_d * (1.0 - cfg.poisson_ratio ** 2) / (math.pi * e_mod * l_we)
    if cfg.crown_profile == 'lundberg':
        return a_coef * np.log(1.0 / (1.0 - x * x))
    # Johns-Gohar: b is the Hertz half-width at the design load, mid-roller inner contact.
    r_roller = d_we / (2.0 * math.cos(eps))
    r_ring = (r_c - h_d * math.cos(a_i)) / math.cos(a_i)
    r_eq = 1.0 / (1.0 / r_roller + 1.0 / r_ring)
    b = math.sqrt(4.0 * (q_d / l_we) * r_eq / (math.pi * e_star))
    a = 0.5 * l_we
    return a_coef * np.log(1.0 / (1.0 - (1.0 - 0.3033 * b / a) * x * x))


def raceway_normals(g: Geometry):
    """In-plane generalised raceway normals a_c = (n_c,r, n_c,z, 0), inner and outer, (n, 3)."""
    a_i = np.zeros((g.n_total, 3))
    a_i[:, :2] = g.n_i
    a_o = np.zeros((g.n_total, 3))
    a_o[:, :2] = g.n_o
    return a_i, a_o


def rest_pose_map(g: Geometry):
    """
    Return the linear map u -> w of the rest pose, w = M u + m0, as (M, m0).

    The pose is that of :meth:`.rollers.RollerSolver.rest_pose`.

    Three conditions per roller: rib approach 0, equal mid-slice approaches at both raceways,
    tilt half the ring's.
    """
    a_i, a_o = raceway_normals(g)
    e3 = np.zeros((g.n_total, 3))
    e3[:, 2] = 1.0
    lhs = np.stack([g.b_f, a_i + a_o, e3], axis=1)               # (n, 3, 3)
    rhs_u = np.stack([g.b_f, a_i, 0.5 * e3], axis=1)              # rows act on u = T delta
    lhs_inv = np.linalg.inv(lhs)
    pose_map = lhs_inv @ rhs_u                                    # (n, 3, 3)
    offset = lhs_inv @ np.array([-g.flange_gap, 0.0, 0.0])        # (n, 3)
    return pose_map, offset


def end_play_rate(g: Geometry) -> float:
    """
    Raceway approach per axial ring motion of a roller in its rest pose (mm/mm).

    A pair's axial end play e_a moves the ring from one bearing's rollers touching to the
    other's: with per-contact play c that is 2 c / rate, so c = rate e_a / 2.
    """
    pose_map, _ = rest_pose_map(g)
    u = g.t_matrix[0, :, 2]                          # roller 0 for a unit ring motion along z
    a_i, _ = raceway_normals(g)
    return abs(float(a_i[0] @ (u - pose_map[0] @ u)))
