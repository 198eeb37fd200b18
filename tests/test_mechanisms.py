"""Mechanisms as data: parsing, exact derivation, generic labels and maps.

The RPR-2PRR is the reference: its derivation from the TOML equations must
give the dedicated code's S_P and eq. (11), and its generic point labels the
dedicated ones. Other mechanisms are checked against independent reference
computations (a brute-force scan of the DKP, circle intersections).
"""
import json
import math
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import flint
import numpy as np
import pytest

from certify.algebra import joint_discriminant, workspace_polynomials
from certify.derive import derive, t_context, tan_half, uses
from certify.errors import InputError
from certify.geometry import Geometry
from certify.labels import decode
from certify.mechanism import builtin_path, exact_number, load, parse_polynomial, reduce_trig
from octree.generic import load_map, pipeline
from octree.labels import point_labels
from octree.regions import mechanism_summary

DATA = Path(__file__).parent / "data"


# --- parsing -------------------------------------------------------------------
def test_numbers_are_exact():
    assert exact_number("15.91") == Fraction(1591, 100)
    assert exact_number(0.1) == Fraction(1, 10)
    with pytest.raises(InputError):
        exact_number("pi")


@pytest.mark.parametrize("text", ["__import__('os').system('true')", "x.real", "cos(x)",
                                  "phi + 1", "x ** 0.5", "x / y", "lambda: 1", "[x]",
                                  "open('f')", "x ** 100"])
def test_polynomial_parser_refuses(text):
    R = flint.fmpq_mpoly_ctx.get(("x", "y", "cos_phi", "sin_phi"), "lex")
    with pytest.raises(InputError):
        parse_polynomial(text, R, {}, ["x", "y"], ["phi"])


def test_polynomial_parser_reads_the_model():
    R = flint.fmpq_mpoly_ctx.get(("x", "cos_phi", "sin_phi"), "lex")
    x, c, s = R.gens()
    p = parse_polynomial("(x - a*cos(phi))^2 / 2 + sin(phi)", R, {"a": Fraction(3)}, ["x"],
                         ["phi"])
    assert p == (x - 3 * c) ** 2 * flint.fmpq(1, 2) + s
    assert reduce_trig(c * c + s * s + s ** 3, ["phi"]) == 1 + s - s * c * c


def _edit(text, old, new):
    assert old in text
    return text.replace(old, new)


@pytest.mark.parametrize("old,new,step", [
    ('leg2 = "(x + d1*cos(phi) - A2x)^2 + (y + d1*sin(phi))^2 - rho2^2"',
     'leg2 = "(x + d1*cos(phi) - A2x)^2 + (y + d1*sin(phi))^2 - rho2^2 - rho1"', "legs"),
    ('leg1 = "x^2 + y^2 - rho1^2"', 'leg1 = "x^2 + y^2 - rho1^3"', "inverse kinematics"),
    ('leg1 = "x^2 + y^2 - rho1^2"', 'leg1 = "x^4 + y^2 - rho1^2"', "dkp elimination"),
])
def test_derivation_names_the_step_it_cannot_do(tmp_path, old, new, step):
    text = _edit(builtin_path("3rpr").read_text(), old, new)
    f = tmp_path / "m.toml"
    f.write_text(text)
    with pytest.raises(InputError, match=step):
        derive(load(str(f)))


def test_bad_descriptions(tmp_path):
    f = tmp_path / "m.toml"
    f.write_text('name = "m"\n[pose]\nx = {kind = "length", domain = ["0", "1"]}\n'
                 '[equations]\nleg1 = "x"\n')
    with pytest.raises(InputError, match="pose"):
        load(str(f))
    with pytest.raises(InputError, match="unknown mechanism"):
        load("nosuch")
    with pytest.raises(InputError, match="unknown parameter"):
        load("3rpr").with_params({"zz": "1"})


# --- derivation ------------------------------------------------------------------
def test_rpr2prr_derivation_gives_the_dedicated_s_p():
    """det A from the TOML equations = 2 S_P of certify.algebra (the paper's IV.B)."""
    d = derive(load("rpr2prr"))
    wp = workspace_polynomials(Geometry())
    R = d.det_a.context()
    x, y = R.gen(R.variable_to_index("x")), R.gen(R.variable_to_index("y"))
    c, s = R.gen(R.variable_to_index("cos_phi")), R.gen(R.variable_to_index("sin_phi"))
    sp = wp.sp.compose(x, y, c, s, ctx=R)
    assert d.det_a == reduce_trig(2 * sp, ["phi"]) or d.det_a == reduce_trig(-2 * sp, ["phi"])
    assert d.det_a_joint_free and d.mode_independent and d.joint_modes
    assert len(d.modes) == 4 and d.dkp_degree == 4


def test_rpr2prr_dkp_discriminant_is_eq11():
    """disc_t of the derived DKP polynomial, with sin alpha2 = y/l2 and cos alpha3 = K/l3,
    is a constant times eq. (11) as derived by the dedicated code."""
    m = load("rpr2prr")
    red = derive(m).reductions[0]
    tctx = t_context(m)
    # the equations hold sin(alpha2) and cos(alpha3) only: write G in those
    Gt = tan_half(reduce_trig(red.G, ["alpha2"], lower="cos"), m, tctx)
    assert not uses(Gt, ["cos_alpha2", "sin_alpha3"])
    disc = Gt.discriminant("t")
    eq11, J = joint_discriminant(Geometry())
    r, yv, K = J.gens()
    names = tctx.names()
    subs = []
    for n in names:
        subs.append({"rho1": r, "sin_alpha2": yv * flint.fmpq(1, 3),
                     "cos_alpha3": K * flint.fmpq(1, 3)}.get(n, J.constant(0)))
    ours = disc.compose(*subs, ctx=J)
    assert not ours.is_zero()
    ratio = ours.leading_coefficient() / eq11.leading_coefficient()
    assert ours == eq11 * ratio


def _brute_dkp_3dof(m, q, n=200000):
    """Independent count: scan phi, solve the two linear equations (F2 - F1, F3 - F1)
    for (x, y) numerically, count sign changes of F1."""
    return len(brute_dkp_angles(m, q, n))


def brute_dkp_angles(m, q, n=200000, window=(-np.pi, np.pi)):
    """The angles phi of the DKP solutions of joint point ``q`` in ``window``, by
    the scan of :func:`_brute_dkp_3dof` (a sign change of F1 between grid points)."""
    # evaluate the constraint polynomials with floats on a phi grid
    phi = np.linspace(window[0], window[1], n, endpoint=False) + 1e-7
    R = m.ring
    names = R.names()
    F = m.polynomials

    def ev(p, X, Y):
        out = np.zeros_like(phi)
        for mon, cf in p.terms():
            t = np.full_like(phi, float(cf))
            for nm, e in zip(names, mon):
                if not e:
                    continue
                val = {"x": X, "y": Y, "cos_phi": np.cos(phi), "sin_phi": np.sin(phi)}.get(nm)
                if val is None:
                    val = np.full_like(phi, q[nm])
                t = t * val ** int(e)
            out += t
        return out

    z = np.zeros_like(phi)
    o = np.ones_like(phi)
    # each difference is affine in (x, y): recover its coefficients by evaluation
    L = [lambda X, Y, k=k: ev(F[k], X, Y) - ev(F[0], X, Y) for k in (1, 2)]
    a = [Lk(o, z) - Lk(z, z) for Lk in L]
    b = [Lk(z, o) - Lk(z, z) for Lk in L]
    e = [Lk(z, z) for Lk in L]
    D = a[0] * b[1] - a[1] * b[0]
    X = (-e[0] * b[1] + e[1] * b[0]) / D
    Y = (-a[0] * e[1] + a[1] * e[0]) / D
    f = ev(F[0], X, Y)
    change = np.sign(f) != np.sign(np.roll(f, 1))
    if window != (-np.pi, np.pi):
        change[0] = False       # not periodic: no wrap-around pair
    return phi[change]


def test_3rpr_dkp_count_matches_a_brute_force_scan():
    m = load("3rpr")
    pipe = pipeline(m)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(25):
        q = {"rho1": 17.0, "rho2": rng.uniform(5, 30), "rho3": rng.uniform(5, 30)}
        code = pipe.point_labels("joint", [[q["rho1"], q["rho2"], q["rho3"]]])[0]
        n = pipe.decode(1, code)["dkp"]
        assert n == _brute_dkp_3dof(m, q)
        seen.add(n)
    assert len(seen) >= 2, "the sample should meet several solution counts"


def test_fivebar_count_is_circle_intersection():
    m = load("fivebar")
    pipe = pipeline(m)
    p = m.param_values
    d, l1, l2 = float(p["d"]), float(p["l1"]), float(p["l2"])
    rng = np.random.default_rng(5)
    Q = rng.uniform(-np.pi, np.pi, (400, 2))
    codes = pipe.point_labels("joint", Q)
    for (t1, t2), c in zip(Q, codes):
        C1 = np.array([-d + l1 * math.cos(t1), l1 * math.sin(t1)])
        C2 = np.array([d + l1 * math.cos(t2), l1 * math.sin(t2)])
        expect = 2 if np.linalg.norm(C1 - C2) < 2 * l2 else 0
        got = pipe.decode(1, c)
        assert got["dkp"] == expect
        assert got["dkp_pos"] + got["dkp_neg"] == got["dkp"]


def test_rpr2prr_generic_labels_equal_the_dedicated_ones():
    pipe = pipeline(load("rpr2prr"))
    rng = np.random.default_rng(1)
    N = 3000
    Q = np.column_stack([rng.uniform(0, 5, N), rng.uniform(-np.pi, np.pi, (N, 2))])
    X = np.column_stack([rng.uniform(-4, 4, N), rng.uniform(-3, 3, N),
                         rng.uniform(-np.pi, np.pi, N)])
    for space, P in (("joint", Q), ("workspace", X)):
        sp = 1 if space == "joint" else 0
        a = pipe.point_labels(space, P)
        b = point_labels(space, P)
        assert all(pipe.decode(sp, i) == decode(sp, j) for i, j in zip(a, b))


def test_a_reached_pose_is_among_its_own_dkp_solutions():
    for name in ("3rpr", "fivebar", str(DATA / "3prr.toml")):
        m = load(name)
        pipe = pipeline(m)
        rng = np.random.default_rng(7)
        lo = [m.domain(v.name)[0] for v in m.pose]
        hi = [m.domain(v.name)[1] for v in m.pose]
        X = rng.uniform(lo, hi, (300, m.dof))
        for mode in range(len(pipe.derivation.modes)):
            for c in pipe.point_labels("workspace", X, mode):
                d = pipe.decode(0, c)
                if d["reachable"]:
                    assert d["dkp_in_aspect"] >= 1 and d["dkp"] >= d["dkp_in_aspect"]


# --- maps ------------------------------------------------------------------------
def _check_map(pipe, m):
    s = mechanism_summary(m)
    total = float(np.prod(m.region.hi - m.region.lo))
    assert math.isclose(float(m.measures().sum()), total, rel_tol=1e-9)
    # a region's interior point has the region's label
    for r in s["regions"]:
        full = np.array(m.region.fixed[:pipe.mechanism.dof], dtype=float)
        full[m.region.axis_index] = r["point"]
        code = pipe.point_labels(s["space"], [full], m.geom.mode)[0]
        if r["leaves"] > 4:
            assert pipe.decode(m.region.space, code) == r["label"]
    return s


def test_3rpr_joint_slice_map(tmp_path):
    pipe = pipeline(load("3rpr"))
    m = pipe.build_map("joint", "rho1=17", depth=6)
    s = _check_map(pipe, m)
    counts = {r["label"]["dkp"] for r in s["regions"]}
    assert {0, 2, 4} <= counts
    f = tmp_path / "m.npz"
    m.save(f)
    assert load_map(f).equals(m)


def test_fivebar_maps_both_spaces():
    pipe = pipeline(load("fivebar"))
    mj = pipe.build_map("joint", depth=6)
    s = _check_map(pipe, mj)
    assert max(r["label"]["dkp"] for r in s["regions"]) == 2
    mw = pipe.build_map("workspace", depth=6, mode=0)
    sw = _check_map(pipe, mw)
    assert sw["w_aspects"] and sw["mode"]["same_in_every_mode"] is False


def test_user_3prr_file_end_to_end(tmp_path):
    out = subprocess.run([sys.executable, "-m", "octree", "map", "workspace",
                          "--mechanism", str(DATA / "3prr.toml"), "--slice", "phi=0",
                          "--depth", "5", "--json", "-o", str(tmp_path / "p.npz"),
                          "--plot", str(tmp_path / "p.png")],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    s = json.loads(out.stdout)
    assert s["mechanism"] == "3prr-test" and s["regions"]
    assert (tmp_path / "p.png").stat().st_size > 0
    again = subprocess.run([sys.executable, "-m", "octree", "regions", str(tmp_path / "p.npz"),
                            "--json"], capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr
    assert json.loads(again.stdout)["regions"] == s["regions"]


# --- command line ----------------------------------------------------------------
def _udom(*args):
    return subprocess.run([sys.executable, "-m", "octree", *args], capture_output=True,
                          text=True, timeout=600)


def test_cli_mechanisms_and_derive():
    out = _udom("mechanisms", "--json")
    assert out.returncode == 0
    names = [m["name"] for m in json.loads(out.stdout)["mechanisms"]]
    assert names == ["rpr2prr", "3rpr", "fivebar"]
    out = _udom("derive", "--mechanism", "fivebar", "--json")
    d = json.loads(out.stdout)
    assert d["dkp"]["degree"] == 2 and len(d["working_modes"]) == 4


@pytest.mark.parametrize("args", [
    ("map", "joint", "--mechanism", "nosuch"),
    ("map", "joint", "--mechanism", "3rpr", "--param", "zz=1"),
    ("map", "joint", "--mechanism", "3rpr", "--slice", "rho9=1"),
    ("map", "workspace", "--mechanism", "fivebar", "--mode", "9"),
    ("cusps", "--mechanism", "3rpr"),
])
def test_cli_refuses_in_one_line(args):
    out = _udom(*args)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1


def test_rpr2prr_characteristic_surface_is_the_dedicated_one():
    """S_C from disc o IK of the TOML equations = S_C of certify.algebra (paper IV.E)."""
    from certify.derive import characteristic_surfaces
    sc = characteristic_surfaces(load("rpr2prr"))
    assert sc is not None and len(sc) == 1
    ref = workspace_polynomials(Geometry()).sc_tan
    ctx = sc[0].context()
    x, y, t = (ctx.gen(ctx.variable_to_index(n)) for n in ("x", "y", "t"))
    ours = sc[0]
    theirs = ref.compose(x, y, t, ctx=ctx)
    assert ours * theirs.leading_coefficient() == theirs * ours.leading_coefficient()
    # a mechanism whose workspace depends on the mode gets no S_C from this route
    assert characteristic_surfaces(load("fivebar")) is None


def test_a_reduction_that_is_not_definite_gets_no_discriminant_test(tmp_path):
    """Legs whose quadratic part is x^2 + 2 y^2: a root of G where D = 0 need not be
    double, so the discriminant test (which relies on it) must not be offered."""
    from certify.derive import discriminant_factors
    text = builtin_path("3rpr").read_text()
    for old in ('"x^2 + y^2 - rho1^2"',
                '"(x + d1*cos(phi) - A2x)^2 + (y + d1*sin(phi))^2 - rho2^2"',
                '"(x + p3x*cos(phi) - p3y*sin(phi))^2 + (y + p3x*sin(phi) + p3y*cos(phi) - A3y)^2 - rho3^2"'):
        new = old.replace("(y", "2*(y", 1).replace("y^2", "2*y^2", 1) if "(y" not in old \
            else old.replace("+ (y", "+ 2*(y", 1)
        text = _edit(text, old, new)
    f = tmp_path / "ellipse.toml"
    f.write_text(text)
    m = load(str(f))
    assert not any(r.definite for r in derive(m).reductions)
    assert discriminant_factors(m, (("rho1", Fraction(17)),)) == ()
    assert all(r.definite for r in derive(load("3rpr")).reductions)


def test_pipelines_are_cached_by_mechanism_and_bounded():
    from octree.generic import PIPELINE_CACHE, pipeline
    fb = load("fivebar")
    assert pipeline(fb) is pipeline(load("fivebar"))      # equal mechanisms share one
    for k in range(PIPELINE_CACHE + 2):                    # an atlas: many designs, once each
        pipeline(fb.with_params({"d": f"{4 + k}/5"}))
    assert pipeline.cache_info().currsize <= PIPELINE_CACHE
