r"""The compiled kernels of the two fluid models of the N-link swimmer, and their derivation.

The package (numba; imported on the first simulation, not with :mod:`aquarom.swimmer`):

* :mod:`~.layout` -- the parameter vector, metric and info columns, gait-table columns, by name
  (no numba);
* :mod:`~.common` -- the gait as data, the motor-limited PD joint, drag integrals, LDL^T;
* :mod:`~.chain` -- chain kinematics, mass matrix, generalised forces (N links, every variant);
* :mod:`~.sc` -- the slender-cylinder vector field and the motor-limit events;
* :mod:`~.sc3` -- the three-link slender-cylinder vector field, unrolled (the fast path);
* :mod:`~.pf` -- the potential-flow reconstruction;
* :mod:`~.hybrid` -- the hybrid SC+PF and Lighthill vector fields (the SC state and joints; derived in
  :mod:`aquarom.swimmer.hybrid` and :mod:`aquarom.swimmer.lighthill`);
* :mod:`~.driver` -- the integration loop over simulations, the metrics, the cache guard.

The user-facing API is :func:`aquarom.swimmer.simulate` / :func:`~aquarom.swimmer.simulate_batch`;
:mod:`aquarom.swimmer.reference` is the independent numpy implementation these kernels are
tested against.

Geometry and coordinates (both models)
======================================
N identical rigid links of length L, numbered from the head; joint j joins link
j and j+1 at the rear end of link j. Link i has heading :math:`\theta_i`, unit
vectors :math:`e_i = (\cos\theta_i, \sin\theta_i)` (along the link, towards the
head) and :math:`n_i = (-\sin\theta_i, \cos\theta_i)`, centroid :math:`c_i`. The
central link b = (N-1)//2 carries the body frame. Generalised coordinates

.. math:: q = [x, y, \theta_b, \phi_1, \dots, \phi_{N-1}],\qquad \phi_j = \theta_{j+1} - \theta_j,

with (x, y) the central link's centroid in the world frame. The world frame is the
initial body frame: the robot starts at the origin with heading 0, its joints at the
commanded angles, at rest. "Forward" is +x (towards the head), "lateral" +y (to the
left). Centroids follow from :math:`c_{i} = c_{i-1} - \tfrac L2 (e_{i-1} + e_i)`
behind the central link and :math:`c_i = c_{i+1} + \tfrac L2(e_{i+1} + e_i)` in front
of it; velocities :math:`\dot c_i = J_i(q)\dot q`, :math:`\omega_i = J_{\omega,i}\dot q`.
A point r of link i moves with :math:`\dot r = \dot c_b + \dot\theta_b\,S(r - c_b) +
\sum_j s_{ij}\dot\phi_j\,S(r - p_j)` (S the rotation by +90 degrees, :math:`p_j` joint j,
:math:`s_{ij} = +1` for joints between the central link and a link behind it,
-1 in front of it, 0 otherwise), which gives the Jacobian columns.

Slender-cylinder model (section III-B), derived by Lagrange's equations
=======================================================================
Each link carries its body inertia (m, I) and a *constant diagonal added-mass
tensor in its own frame* (per-link :math:`m_{ff}` along the link, :math:`m_{LL}` across
it, :math:`m_{\theta\theta}` in rotation, see :class:`SwimmerParams` for the per-link /
total reading). With :math:`u_i = e_i\cdot\dot c_i`, :math:`w_i = n_i\cdot\dot c_i` the
kinetic energy of bodies and fluid is Kirchhoff's

.. math:: T = \tfrac12\sum_i \big[ m_u u_i^2 + m_w w_i^2 + I_t\omega_i^2 \big],\quad
          m_u = m + m_{ff},\; m_w = m + m_{LL},\; I_t = I + m_{\theta\theta},

i.e. :math:`T = \tfrac12 \dot q^T M(q)\dot q` with
:math:`M = \sum_i m_u J_{u,i}^TJ_{u,i} + m_w J_{n,i}^TJ_{n,i} + I_t J_{\omega,i}^TJ_{\omega,i}`
(:math:`J_{u,i} = e_i^TJ_i`, :math:`J_{n,i} = n_i^TJ_i`). Lagrange's equations
:math:`\tfrac{d}{dt}\partial T/\partial\dot q - \partial T/\partial q = Q` are evaluated
link by link by virtual power: the world-frame momentum of link i is
:math:`P_i = A_i\dot c_i` with :math:`A_i = m_u e_ie_i^T + m_w n_in_i^T`, and

.. math:: \sum_i J_i^T\big(\dot P_i - F_i\big) + J_{\omega,i}^T\big(I_t\dot\omega_i
          + \dot c_i\times P_i - \tau_i\big) = 0,

where :math:`\dot P_i = A_i\ddot c_i + \omega_i(m_u - m_w)(w_i e_i + u_i n_i)` and
:math:`\dot c_i\times P_i = (m_w - m_u)u_iw_i` is the Munk moment (the
:math:`\partial T/\partial\theta_i` term). With :math:`\ddot c_i = J_i\ddot q + a_i^0`
(:math:`a_i^0` the velocity-product accelerations, sums of :math:`\tfrac L2\omega_k^2 e_k`)
this is :math:`M\ddot q = Q - h(q,\dot q)`, solved by Cholesky. The paper's
:math:`F_{An} = -R(M_aR^T\ddot p)` omits the :math:`\dot R` terms (the Munk moment and the
:math:`\omega`-coupled forces); it is not the derivative of a momentum and breaks the energy
balance (it injects :math:`\sum_i\omega_i(m_u - m_w)u_iw_i`), so it is not the default.
``SwimmerParams(added_mass_form="paper")`` selects it for comparison: the same :math:`M`, with
:math:`h` reduced to :math:`A_ia_i^0` (no :math:`\omega(m_u-m_w)` forces, no Munk moment).
With ``added_mass_origin="inner_joint"`` the added-mass tensor of each outer link is diagonal
about its inner joint :math:`p_i = c_i + a_ie_i` (:math:`a_i = \mp L/2`): its kinetic energy
:math:`\tfrac12[m_{ff}u_i^2 + m_{LL}(w_i + a_i\omega_i)^2 + m_{\theta\theta}\omega_i^2]` is that of a
second "part" of the link, treated by the same equations at :math:`p_i` (transverse Jacobian
row :math:`J_{n,i} + a_iJ_{\omega,i}`, velocity-product acceleration :math:`a_i^0 - a_i\omega_i^2e_i`),
the body part staying at the centroid.
Joint reaction forces are eliminated by the generalised
coordinates (they do no work); :mod:`aquarom.swimmer.reference` recovers them from a
Newton-Euler formulation with the joints as constraints, which is also the independent
check of these equations.

Generalised forces :math:`Q`:

* **drag** (eq. 1): per link, in its frame, :math:`F = -(C_{df}\,u|u|,\; C_{dL}\,w_{cp}|w_{cp}|)`
  with :math:`w_{cp}` the transverse velocity at the centre of pressure (a point on the
  link axis, :class:`SwimmerParams` ``center_of_pressure``), applied there; the axial
  velocity is the same at every point of the axis. With ``transverse_drag="strip"`` the
  transverse drag is instead integrated along the link, :math:`-(C_{dL}/L)\int w(s)|w(s)|ds`
  with its moment (strip theory; exact piecewise Gauss-Legendre). The drag power
  :math:`-C_{df}|u|^3 - C_{dL}|w_{cp}|^3 \le 0` is integrated as the state ``drag_dissipation``.
* **joints**: :math:`\tau_j = \mathrm{clip}(-k(\phi_j - \phi_{j,d}) - b(\dot\phi_j - \dot\phi_{j,d}))`,
  the PD law of section III-D limited by the motor model (see :class:`SwimmerParams`);
  :math:`Q_{\phi_j} = \tau_j`. With the parameter slot ``torque_command = 1`` (the environments'
  torque actions, :mod:`aquarom.envs.swimmer`) the joint's command signal is the torque demand
  itself, :math:`\tau_j = \mathrm{clip}(\tau_{j,d}(t))`, through the same motor limit and events. The integrated states ``positive_work`` and ``net_work``
  are :math:`\int\sum_j\max(\tau_j\dot\phi_j, 0)dt` and :math:`\int\sum_j\tau_j\dot\phi_j dt`.

Energy balance: ``net_work = T(t) - T(0) + drag_dissipation`` (tested). With the fluid
forces off (no drag) the impulse :math:`\sum_i P_i` and the angular impulse
:math:`\sum_i c_i\times P_i + I_t\omega_i` are conserved (tested).

Potential-flow model (section III-A)
====================================
The model of Kanso, Marsden, Rowley & Melli-Huber (2005), "Locomotion of articulated
bodies in a perfect fluid" (J. Nonlinear Sci. 15), as used by Melli, Rowley & Rufat
(2006), "Motion planning for an articulated body in a perfect planar fluid" (SIAM J.
Appl. Dyn. Syst. 5): N ellipses (semi-axes :math:`a = \alpha l`, :math:`b = \beta l`) in an
unbounded ideal fluid, hydrodynamically decoupled (each ellipse carries the added mass
of an isolated ellipse: :math:`\rho\pi b^2` along its major axis, :math:`\rho\pi a^2` across
it, :math:`\rho\pi(a^2-b^2)^2/8` in rotation), neutrally buoyant by default
(:math:`m = \rho\pi ab`, :math:`I = m(a^2+b^2)/4`), pinned at virtual pivots
:math:`(\alpha+\epsilon)l` from each centre. The total kinetic energy is the same
quadratic form :math:`\tfrac12\dot q^TM(q)\dot q` as above with these masses. The
Lagrangian is invariant under rigid motions of the plane, so the momentum
:math:`p = M_{gg}\dot q_g + M_{gr}\dot r` conjugate to :math:`q_g = (x, y, \theta_b)` is
conserved; starting from rest it stays zero, which gives the reconstruction equation
(Kanso et al., zero-momentum case)

.. math:: \dot q_g = -M_{gg}(r)^{-1}M_{gr}(r)\,\dot r = -A(r)\dot r,

with :math:`M_{gg}` the locked inertia and :math:`A` the local connection (here in world
coordinates; in the body frame it is :math:`\xi = -\mathbb{A}(r)\dot r`). The shape
r(t) follows the gait exactly. Lengths are nondimensional with :math:`\alpha = 1`,
:math:`\epsilon = 0.1` and re-dimensioned by :math:`l = L / (2(\alpha+\epsilon))`; the
connection is homogeneous in :math:`\dot r` and depends on mass ratios only, so time
and density need no scaling. A reciprocal gait (a shape path that retraces itself)
gives exactly no net motion. The PF model has no joint torques, work or drag: those
metrics are NaN.

Integration
===========
:mod:`aquarom.integrate.dopri5` (Dormand-Prince 5(4), PI step control, dense output),
compiled together with the vector fields; it restarts at every corner of the gait
(the Buehler clock's two corners per stroke, the samples of a linearly interpolated
trajectory), where the commanded rate jumps. The motor limit switching on and off is
a kink in the state, not in time: the SC kernels treat it as an event, locating the
switching time on the dense output, cutting the step there and restarting (see
:mod:`~.sc` and :mod:`~.driver`), so step-size control is not spent on it.
"""

from __future__ import annotations
