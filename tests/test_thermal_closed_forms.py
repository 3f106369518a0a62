"""The 3D steady thermal solver against closed forms (docs/verification.md), meshed by fem3d.mesh.

Each case: mesh with the project's mesher, solve with ``fem3d.thermal.solve``, compare nodal values
with a series or closed form evaluated at the nodes' own positions (the faceted mesh has its
nodes on the true surface), and check the heat balance.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize, special

from fem3d.mesh import mesh_coaxial, mesh_cylinder
from fem3d.problem import ContactPair, Face, Source, ThermalProblem
from fem3d.thermal import solve

T_AIR = 20.0


def radius(mesh):
    return np.hypot(mesh.points_m[:, 1], mesh.points_m[:, 2])


def nearest(mesh, x_m, r_m, nodes=None):
    """Index of the node nearest to axial position x and radius r."""
    idx = np.arange(mesh.n_nodes) if nodes is None else np.unique(nodes)
    d = np.hypot(mesh.points_m[idx, 0] - x_m, radius(mesh)[idx] - r_m)
    return int(idx[np.argmin(d)])


# ----------------------------------------------------------------------------- closed forms
def band_flux_series(r, x, R=0.02, L=1.0, k=50.0, h=10.0, q=1000.0, a=0.45, b=0.55, terms=4000, mean=False):
    """Rise of a solid cylinder with a band flux q on a <= x <= b, h on the side, adiabatic ends.

    theta = a_0 + sum_m a_m I0(beta_m r) cos(beta_m x), beta_m = m pi / L (Carslaw & Jaeger,
    *Conduction of Heat in Solids*, sec. 8.2), with k a_m beta I1(beta R) + h a_m I0(beta R) = q_m,
    q_m the cosine coefficients of the band.  ``mean``: the cross-section mean (I0 -> 2 I1 / (beta R)).
    Scaled Bessel functions (i0e, i1e) keep large beta finite.
    """
    m = np.arange(1, terms + 1)
    beta = m * np.pi / L
    q_m = 2.0 * q / (m * np.pi) * (np.sin(beta * b) - np.sin(beta * a))
    a_m = q_m / (k * beta * special.i1e(beta * R) + h * special.i0e(beta * R))  # times exp(-beta R)
    if mean:
        shape = 2.0 * special.i1e(beta * R) / (beta * R)
    else:
        shape = special.i0e(beta * r) * np.exp(beta * (r - R))
    return q * (b - a) / (L * h) + float(np.sum(a_m * shape * np.cos(beta * x)))


def finite_cylinder_series(r, x, R=0.05, L=0.2, k=20.0, h_side=100.0, h_0=50.0, h_L=200.0, q=1e5, terms=400):
    """Rise of a finite cylinder with generation q and convection on all faces.

    theta = theta_inf(r) + sum_n J0(l_n r) (C_n e^{-l_n x} + D_n e^{-l_n (L - x)}), with
    theta_inf = qR/(2h) + q(R^2 - r^2)/(4k) the infinite cylinder, l_n R J1(l_n R) = Bi J0(l_n R),
    and C_n, D_n from the Robin conditions at both ends applied to the Fourier-Bessel coefficient
    c_n of theta_inf (Carslaw & Jaeger sec. 8.3; Ozisik, *Heat Conduction*, ch. 3).
    """
    Bi = h_side * R / k
    f = lambda s: s * special.j1(s) - Bi * special.j0(s)  # noqa: E731
    grid = np.linspace(1e-9, (terms + 2) * np.pi, 100 * terms)
    v = f(grid)
    brackets = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0][:terms]
    lam = np.array([optimize.brentq(f, grid[i], grid[i + 1]) for i in brackets]) / R
    alpha, beta = q * R / (2 * h_side) + q * R**2 / (4 * k), q / (4 * k)
    total = alpha - beta * r**2
    for l in lam:
        int0 = R * special.j1(l * R) / l  # int_0^R J0(l r) r dr
        int2 = R**3 / l * special.j1(l * R) - 2 * R**2 / l**2 * special.jv(2, l * R)  # int_0^R r^3 J0 dr
        norm = R**2 / 2 * (special.j0(l * R) ** 2 + special.j1(l * R) ** 2)
        c = (alpha * int0 - beta * int2) / norm
        e = np.exp(-l * L)
        # x = 0: k psi' - h_0 psi = h_0 c;  x = L: -k psi' - h_L psi = h_L c
        C, D = np.linalg.solve(
            [[-k * l - h_0, (k * l - h_0) * e], [(k * l - h_L) * e, -k * l - h_L]], [h_0 * c, h_L * c]
        )
        total = total + special.j0(l * r) * (C * np.exp(-l * x) + D * np.exp(-l * (L - x)))
    return total


def test_series_reproduce_design_numbers():
    """The series above give docs/verification.md's worked numbers before they judge the solver."""
    assert band_flux_series(0.02, 0.5) == pytest.approx(20.6295, abs=1e-4)
    assert band_flux_series(0.0, 0.5, mean=True) == pytest.approx(20.5501, abs=1e-4)
    assert band_flux_series(0.0, 0.0, mean=True) == pytest.approx(4.8784, abs=1e-4)
    for (r, x), ref in zip(((0, 0.1), (0.05, 0.1), (0, 0), (0, 0.2)), (23.8574, 21.2194, 22.4799, 15.8820)):
        assert finite_cylinder_series(r, x) == pytest.approx(ref, abs=1e-4)


# ----------------------------------------------------------------------------- solver cases
def test_solid_cylinder_generation_and_convection():
    """theta(r) = qR/(2h) + q(R^2 - r^2)/(4k) (docs/verification.md), adiabatic ends."""
    R, L, k, h, q = 0.02, 0.1, 50.0, 100.0, 1e6
    mesh = mesh_cylinder(R, L, 0.003)
    power = q * mesh.tet_volumes_m3().sum()
    prob = ThermalProblem(
        {"cyl": k}, (Face("side", h_W_per_m2K=h),), T_AIR, sources=(Source("gen", power, part="cyl"),)
    )
    res = solve(mesh, prob)
    assert res.converged and res.residual < 10 * prob.linear_rtol
    r = radius(mesh)
    exact = q * R / (2 * h) + q * (R**2 - r**2) / (4 * k)
    rise = q * R / (2 * h) + q * R**2 / (4 * k)
    assert np.max(np.abs(res.T_C - T_AIR - exact)) < 0.01 * rise
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-9
    assert res.heat_balance["losses_W"]["side"] == pytest.approx(power, rel=1e-9)


def test_finite_cylinder_convection_on_all_faces():
    R, L = 0.05, 0.2
    mesh = mesh_cylinder(R, L, 0.006)
    faces = (Face("side", h_W_per_m2K=100.0), Face("end0", h_W_per_m2K=50.0), Face("end1", h_W_per_m2K=200.0))
    power = 1e5 * mesh.tet_volumes_m3().sum()
    prob = ThermalProblem({"cyl": 20.0}, faces, T_AIR, sources=(Source("gen", power, part="cyl"),))
    res = solve(mesh, prob)
    assert res.converged
    side = mesh.facets["side"]
    for r_ref, x_ref, ref in ((0, L / 2, 23.8574), (R, L / 2, 21.2194), (0, 0, 22.4799), (0, L, 15.8820)):
        node = nearest(mesh, x_ref, r_ref, side if r_ref > 0 else None)
        x, r = mesh.points_m[node, 0], radius(mesh)[node]
        exact = finite_cylinder_series(r, x)
        assert abs(exact - ref) < 0.02 * ref  # the node lies close to the reference point
        assert res.T_C[node] - T_AIR == pytest.approx(exact, rel=0.01)
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-9


def test_band_flux_on_cylinder():
    R, L, band = 0.02, 1.0, (0.45, 0.55)
    mesh = mesh_cylinder(R, L, 0.004, band_m=band)
    q = 1000.0
    power = q * mesh.facet_areas_m2("band").sum()
    prob = ThermalProblem(
        {"cyl": 50.0}, (Face("side", h_W_per_m2K=10.0),), T_AIR, sources=(Source("band", power, role="band"),)
    )
    res = solve(mesh, prob)
    assert res.converged
    side = mesh.facets["side"]
    for x_ref in (0.5, 0.0, 0.3):
        node = nearest(mesh, x_ref, R, side)
        exact = band_flux_series(radius(mesh)[node], mesh.points_m[node, 0])
        assert res.T_C[node] - T_AIR == pytest.approx(exact, rel=0.01), x_ref
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-9


def test_coaxial_cylinders_gap_conductance():
    """Jump Q'/(2 pi a h_c) across the gap (docs/verification.md); all heat of the inner body crosses it."""
    a, b, L, k, h_c, h, q = 0.02, 0.04, 0.1, 50.0, 300.0, 20.0, 1e5
    mesh = mesh_coaxial(a, b, L, 0.004)
    iface = mesh.interfaces[0]
    inner = mesh.tet_part == mesh.part_index("inner")
    power = q * mesh.tet_volumes_m3()[inner].sum()
    prob = ThermalProblem(
        {"inner": k, "outer": k},
        (Face("outer_side", h_W_per_m2K=h),),
        T_AIR,
        sources=(Source("gen", power, part="inner"),),
        contacts=(ContactPair(iface.outer_role, iface.inner_role, h_c),),
    )
    res = solve(mesh, prob)
    assert res.converged
    jump = np.mean(res.T_C[iface.inner_nodes] - res.T_C[iface.outer_nodes])
    Q_per_m = q * np.pi * a**2
    assert jump == pytest.approx(Q_per_m / (2 * np.pi * a * h_c), rel=0.02)
    through_gap = -res.heat_balance["contacts_W"][f"{iface.outer_role}->{iface.inner_role}"]
    assert through_gap == pytest.approx(power, rel=1e-6)
    # the outer tube: log profile under the film drop (Incropera eq. 3.27)
    r = radius(mesh)
    outer_nodes = np.unique(mesh.tets[~inner])
    exact = Q_per_m / (2 * np.pi * b * h) + Q_per_m / (2 * np.pi * k) * np.log(b / r[outer_nodes])
    assert np.max(np.abs(res.T_C[outer_nodes] - T_AIR - exact)) < 0.01 * exact.max()


@pytest.mark.parametrize("radiation, free_convection", [(True, False), (False, True), (True, True)])
def test_fixed_point_of_radiation_and_free_convection(radiation, free_convection, bench_spec):
    """Solid cylinder, uniform generation, adiabatic ends, losing heat by radiation
    eps sigma (T_s^4 - T_a^4) (reference eq. 3.3, not linearised here) and/or Morgan free convection
    h(T_s) (T_s - T_a) (eq. 3.15): T_s solves P/A = loss(T_s), the interior is T_s + q(R^2 - r^2)/(4k)."""
    from ballscrew.physics import convection

    air = bench_spec.operation.ambient_C
    R, L, k, q, eps = 0.02, 0.05, 50.0, 2e5, 0.8
    mesh = mesh_cylinder(R, L, 0.004)
    power = q * mesh.tet_volumes_m3().sum()
    area = mesh.facet_areas_m2("side").sum()
    face = Face("side", group="other", diameter_m=2 * R, emissivity=eps if radiation else 0.0)
    if not free_convection:
        face = Face("side", h_W_per_m2K=0.0, emissivity=eps)
    prob = ThermalProblem({"cyl": k}, (face,), air, sources=(Source("gen", power, part="cyl"),), spec=bench_spec)
    res = solve(mesh, prob)
    assert res.converged and res.iterations > 2

    def loss(Ts):
        out = 0.0
        if radiation:
            out += eps * convection.SIGMA_W_PER_M2K4 * ((Ts + 273.15) ** 4 - (air + 273.15) ** 4)
        if free_convection:
            out += float(convection.h_for_role(bench_spec, "other", 2 * R, Ts)) * (Ts - air)
        return out - power / area

    Ts = optimize.brentq(loss, air + 1e-6, air + 500.0)
    r = radius(mesh)
    exact = Ts + q * (R**2 - r**2) / (4 * k)
    assert np.max(np.abs(res.T_C - exact)) < 0.01 * (exact.max() - air)
    assert abs(res.heat_balance["relative_mismatch"]) < 1e-9
