"""The contact force law: Hookean spring-dashpot normal force and Cundall-Strack friction.

Paper Eqs. (2)-(5). For a contact with unit normal n (pointing at disk i) and tangent
t = (-n_y, n_x), the force on i is F_n n + F_t t and the torque on i (and on its partner) is
-R F_t. The normal force is not clipped at zero: the restitution coefficient the paper quotes
(e_n = 0.058) is that of the unclipped linear spring-dashpot.

Eq. (3) as printed caps with sign(zeta), F_t = -min(mu |F_n|, |F_s|) sign(zeta); below the cap
that would turn the dashpot's share of F_s against zeta whenever the dashpot outweighs the
spring, so F_t = F_s below the cap and the cap takes the sign of F_s (the usual Cundall-Strack
form, LAMMPS's too; DESIGN.md: "F_s ... capped at mu |F_n|").

At the Coulomb cap the tangential spring is rescaled so that the spring alone sits on the
cap, zeta = -F_t / k_s (the paper leaves this open; it is the usual Cundall-Strack choice and
lets a sliding contact stick again as soon as the drive reverses).

The normal dashpots see the velocity predicted at the step (sim/step.py), so the restitution
coefficient is that of the analytic spring-dashpot to second order in dt; the remaining error
comes from where inside a step a contact opens and closes. Integrating the force over the
closed part of a contact's first and last step was tried, measured once and removed: it
converges for dt << 1e-4 but is worse at the dt that matter here (1.6% against 0.7% of e_n at
dt = 2e-4, disk-disk), so the plain sample stays.
"""
import math

from sim.jit import helper

from sim.params import DT, GAMMA_N, GAMMA_S, K_N, K_S, MU


@helper
def contact_force(overlap, v_n, v_t, zeta_old, p, advance, friction):
    """Normal and tangential force of one contact, Eqs. (2)-(5), and the updated spring zeta.

    v_n is the normal relative velocity (positive when separating), v_t the tangential
    relative velocity at the contact point; with advance the spring integrates v_t dt first.
    friction is a compile-time constant of the calling kernel (sim.step.kernel_for).
    """
    f_n = p[K_N] * overlap - p[GAMMA_N] * v_n
    if not friction:
        return f_n, 0.0, 0.0
    zeta = zeta_old + v_t * p[DT] if advance else zeta_old
    f_s = -p[K_S] * zeta - p[GAMMA_S] * v_t
    cap = p[MU] * abs(f_n)
    if abs(f_s) > cap:
        f_t = math.copysign(cap, f_s)
        zeta = -f_t / p[K_S] if p[K_S] > 0.0 else 0.0
    else:
        f_t = f_s
    return f_n, f_t, zeta
