"""The constants and switches every pair function reads, packed once per run.

`Physics` is a NamedTuple so Numba passes it by value into the stages. The switches come
from the stage plan (`twinsph.plan`): a term a scene does not need is never evaluated.
"""

from typing import NamedTuple

import numpy as np

from ..parameters import contact_law
from ..scene import Parameters
from .kernels import KERNEL_IDS, kernel_norm, kernel_w


class Physics(NamedTuple):
    dim: int
    kernel_id: int
    h: float  # smoothing length [m]
    alpha_d: float  # kernel normalisation [1/m^d]
    inv_h: float  # 1/h [1/m]
    grad_norm: float  # alpha_d / h^2, the scale of gradient_factor [1/m^(d+2)]
    support: float  # 2h [m]
    rho0: float
    c0: float
    gamma: float
    B: float  # Tait stiffness c0^2 rho0 / gamma [Pa]
    p_background: float
    alpha: float  # artificial viscosity
    nu: float  # laminar kinematic viscosity [m^2/s]
    delta: float  # delta-SPH coefficient
    eta2: float  # 0.01 h^2, keeps 1/(r^2 + eta^2) finite [m^2]
    beta_wall: float  # 0.02 c0^2, Monaghan (2005) boundary strength [m^2/s^2]
    gravity: np.ndarray  # (d,) [m/s^2]
    cfl: float
    summation: bool  # density by summation (else continuity)
    use_delta: bool
    use_artificial_viscosity: bool
    use_laminar_viscosity: bool
    use_shifting: bool
    shift_coefficient: float  # CFL Ma (2h)^2 [m^2]
    w_dx: float  # W(dx), the kernel at one particle spacing [1/m^d]
    use_walls: bool
    use_bodies: bool
    use_gravity: bool
    hydrostatic_delta: bool  # delta_method 'fourtakas': the diffusion less its hydrostatic part
    one_pass: bool  # integrator 'verlet-dualsphysics': the force pass also sums the density rate
    delta_lagged: bool  # one_pass: the diffusion from rho^{n-1} (rho_start), not rho^n
    dbc: bool  # boundary 'dbc': walls carry a density and a pressure (Crespo et al. 2007)
    adami: bool  # boundary 'adami': the walls' pressure extrapolated from the fluid (Adami
    # et al. 2012)
    pressure_walls: bool  # dbc or adami: walls are pressure neighbours of the fluid
    pressure_bodies: bool  # adami: body particles too, their pressure extrapolated as a
    # wall's, with the body's acceleration; body-wall and body-body contact by a spring
    no_slip: bool  # adami, wall_slip 'no-slip': the viscous terms of the fluid's pairs with
    # wall and body particles see their no-slip velocity 2 v_w - v~_w (Adami et al. 2012,
    # eqs. 22-23), which the wall-pressure stage stores in v_visc
    contact_distance: float  # the springs' rest length: 2 dx (CONTACT_REST_SPACINGS) [m]
    contact_stiffness: float  # omega^2 = (c0/h)^2 [1/s^2]
    contact_damping: float  # 2 zeta omega, zeta = CONTACT_DAMPING_RATIO [1/s]


def make_physics(params: Parameters, has_walls: bool, has_bodies: bool) -> Physics:
    kernel_id = KERNEL_IDS[params.kernel]
    gravity = np.asarray(params.gravity, dtype=np.float64)
    alpha_d = kernel_norm(kernel_id, params.dim, params.h)
    contact = contact_law(params)
    return Physics(
        dim=params.dim,
        kernel_id=kernel_id,
        h=params.h,
        alpha_d=alpha_d,
        inv_h=1.0 / params.h,
        grad_norm=alpha_d / (params.h * params.h),
        support=params.support,
        rho0=params.rho0,
        c0=params.c0,
        gamma=params.gamma,
        B=params.B,
        p_background=params.p_background,
        alpha=params.alpha,
        nu=params.nu,
        delta=params.delta,
        eta2=0.01 * params.h**2,
        beta_wall=0.02 * params.c0**2,
        gravity=gravity,
        cfl=params.cfl,
        summation=params.density_method == "summation",
        use_delta=params.density_method == "continuity" and params.delta > 0,
        use_artificial_viscosity=params.alpha > 0,
        use_laminar_viscosity=params.nu > 0,
        use_shifting=params.shifting,
        shift_coefficient=params.cfl * (params.u_ref / params.c0) * (2.0 * params.h) ** 2,
        w_dx=kernel_w(kernel_id, params.dx / params.h, alpha_d),
        use_walls=has_walls,
        use_bodies=has_bodies,
        use_gravity=bool(np.any(gravity != 0.0)),
        hydrostatic_delta=params.delta_method == "fourtakas",
        one_pass=params.integrator == "verlet-dualsphysics",
        delta_lagged=(params.delta_lagged and params.integrator == "verlet-dualsphysics"
                      and params.density_method == "continuity" and params.delta > 0),
        dbc=params.boundary == "dbc" and has_walls,
        adami=params.boundary == "adami" and has_walls,
        pressure_walls=params.boundary in ("dbc", "adami") and has_walls,
        pressure_bodies=params.boundary == "adami" and has_bodies,
        no_slip=(params.boundary == "adami" and (has_walls or has_bodies)
                 and params.wall_slip == "no-slip"),
        contact_distance=contact[0],
        contact_stiffness=contact[1],
        contact_damping=contact[2],
    )
