/* The muscles' step after a solver step, compiled (amputee_gym/solver/muscles.py).
 *
 * For muscle elements with Geyer & Herr's curves, a first-order activation, a compliant
 * tendon and fibre damping (every unit of the shipped muscle walkers), this is the step of
 * MuscleTendonUnit.step and its metabolic rate (Umberger2010.rates), operation for
 * operation as the Python reference writes them, so that both round alike:
 *
 *   a' = u + (a - u) exp(-h / tau);
 *   the fibre's backward-Euler step solved in its normalised velocity v: the v at which the
 *   fibre at l_M' = l_M + h v_max l_opt v, moving at v, balances its tendon, by Brent's
 *   method in a bracket grown from v = 0 (steps of 0.05, doubled), l_M' kept between the
 *   fibre's width and l_MTU - l_slack / 2;
 *   the metabolic energy h * sum of the muscles' rates at (u, a', l_M', (l_M' - l_M) / h).
 *
 * Brent's method here and SciPy's brentq (the Python reference's) are both Brent's (1973)
 * algorithm to the same tolerances, but their iterates may differ in the last bits: the
 * fibre lengths agree to the solver's tolerance, not bit for bit (tests/test_muscle_step.py).
 *
 * The parameters of muscle k are prm[k * MS_NPARAM + MS_*]; the metabolic options are
 * opt[MO_*]. muscle_step returns 0, or k + 1 for the first muscle k whose excitation lies
 * outside [0, 1] or whose fibre finds no balancing length, or none within Brent's 100
 * iterations (the caller then takes the Python step, which names what is wrong).
 */
#include <math.h>

enum { MS_FMAX, MS_LOPT, MS_LSLACK, MS_VMAX, MS_WIDTH, MS_BETA, MS_TAU, MS_W, MS_C, MS_K, MS_N, MS_EPSREF,
       MS_RSLOW, MS_MASS, MS_WIDTH2, MS_NPARAM };
enum { MO_AEROBIC, MO_BHARGAVA, MO_NEGWORK, MO_FORBID_NEG, MO_MIN_HEAT, MO_NOPT };

#define MS_FAST_LENGTHENING_SLOPE 0.01
#define MS_PI 3.141592653589793

static double ms_max(double a, double b) { return a >= b ? a : b; }  /* Python's max(a, b) */
static double ms_min(double a, double b) { return b < a ? b : a; }   /* Python's min(a, b) */

static double gh_fl(const double *m, double lm) { return exp(m[MS_C] * pow(fabs((lm - 1.0) / m[MS_W]), 3.0)); }
static double gh_fpe(const double *m, double lm) { return pow(ms_max(lm - 1.0, 0.0) / m[MS_W], 2.0); }
static double gh_fbe(const double *m, double lm) {
    return pow(ms_max(1.0 - m[MS_W] - lm, 0.0) / (0.5 * m[MS_W]), 2.0);
}
static double gh_fv(const double *m, double v) {
    double K = m[MS_K], N = m[MS_N];
    if (v < 0.0) return (1.0 + v) / (1.0 - K * v);
    double vl = ms_min(v, 1.0);
    return N + (N - 1.0) * (vl - 1.0) / (7.56 * K * vl + 1.0) + ms_max(v - 1.0, 0.0) / MS_FAST_LENGTHENING_SLOPE;
}
static double gh_ft(const double *m, double lt) { return pow(ms_max(lt - 1.0, 0.0) / m[MS_EPSREF], 2.0); }

typedef struct { const double *m; double a, l_m, l_mtu, v_scale, h2; } ms_fibre;

/* the fibre's force along the tendon less the tendon's, at the normalised velocity v */
static double ms_residual(const ms_fibre *f, double v) {
    const double *m = f->m;
    double x = f->l_m + f->v_scale * v;
    double lm = x / m[MS_LOPT];
    double cos_a = f->h2 > 0.0 ? sqrt(ms_max(x * x - f->h2, 0.0)) / x : 1.0;
    double fl = gh_fl(m, lm), fpe = gh_fpe(m, lm), fbe = gh_fbe(m, lm);
    double fv = gh_fv(m, v);
    double fiber = f->a * fl * fv + fpe - fbe + m[MS_BETA] * v + fpe * (fv - 1.0);
    double tendon = ms_max(gh_ft(m, (f->l_mtu - x * cos_a) / m[MS_LSLACK]), 0.0);
    return fiber * cos_a - tendon;
}

/* Brent's (1973) root of the residual in [a, b], where it changes sign (fa, fb at the ends),
 * to |step| <= (xtol + rtol |b|) / 2 */
static double ms_brent(const ms_fibre *f, double a, double b, double fa, double fb, double xtol, double rtol) {
    double c = a, fc = fa, d = b - a, e = d;
    for (int it = 0; it < 100; it++) {
        if ((fb > 0.0 && fc > 0.0) || (fb < 0.0 && fc < 0.0)) { c = a; fc = fa; d = b - a; e = d; }
        if (fabs(fc) < fabs(fb)) { a = b; b = c; c = a; fa = fb; fb = fc; fc = fa; }
        double tol = 0.5 * (xtol + rtol * fabs(b));
        double mid = 0.5 * (c - b);
        if (fb == 0.0 || fabs(mid) <= tol) return b;
        if (fabs(e) >= tol && fabs(fa) > fabs(fb)) {
            double s = fb / fa, p, q;
            if (a == c) {  /* the secant */
                p = 2.0 * mid * s;
                q = 1.0 - s;
            } else {       /* inverse quadratic interpolation */
                double qq = fa / fc, r = fb / fc;
                p = s * (2.0 * mid * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if (p > 0.0) q = -q; else p = -p;
            if (2.0 * p < ms_min(3.0 * mid * q - fabs(tol * q), fabs(e * q))) { e = d; d = p / q; }
            else { d = mid; e = mid; }
        } else { d = mid; e = mid; }
        a = b; fa = fb;
        b += fabs(d) > tol ? d : (mid > 0.0 ? tol : -tol);
        fb = ms_residual(f, b);
    }
    return NAN;  /* no convergence in 100 iterations (SciPy's brentq raises): the caller falls back */
}

/* the fibre's length after the step, or NAN where no length in range balances it */
static double ms_fibre_step(const double *m, double a1, double l_m, double l_mtu, double h) {
    double width = m[MS_WIDTH];
    double floor_ = width + 1e-6 * m[MS_LOPT];
    double ceiling = l_mtu - 0.5 * m[MS_LSLACK];
    if (!(ceiling > floor_)) return NAN;
    ms_fibre f = {m, a1, l_m, l_mtu, h * (m[MS_VMAX] * m[MS_LOPT]), m[MS_WIDTH2]};
    double lo_v = (floor_ - l_m) / f.v_scale, hi_v = (ceiling - l_m) / f.v_scale;
    double start = ms_min(ms_max(0.0, lo_v), hi_v);
    double r0 = ms_residual(&f, start);
    if (r0 == 0.0) return ms_min(ms_max(l_m, floor_), ceiling);
    /* the bracket: the step doubled from 0.05, down if r0 > 0 else up, within [lo_v, hi_v] */
    double lo = start, hi = start, r_lo = r0, r_hi = r0, step = 0.05;
    for (int i = 0; i < 60; i++) {
        if (r0 > 0.0) {
            lo = ms_max(lo - step, lo_v);
            r_lo = ms_residual(&f, lo);
            if (r_lo <= 0.0 || lo == lo_v) break;
        } else {
            hi = ms_min(hi + step, hi_v);
            r_hi = ms_residual(&f, hi);
            if (r_hi >= 0.0 || hi == hi_v) break;
        }
        step *= 2.0;
    }
    if (r_lo * r_hi > 0.0) return NAN;
    double v = ms_brent(&f, lo, hi, r_lo, r_hi, 1e-14, 1e-14);
    return isnan(v) ? NAN : l_m + f.v_scale * v;
}

/* Umberger (2003, 2010)'s rate [W] of one muscle, as Umberger2010.rates */
static double ms_metabolic(const double *m, const double *opt, double u, double a, double l_m, double v_m) {
    double lm = l_m / m[MS_LOPT];
    double fl = gh_fl(m, lm), fv = gh_fv(m, v_m / (m[MS_VMAX] * m[MS_LOPT]));
    double active = m[MS_FMAX] * a * fl * fv;
    double A = u > a ? u : 0.5 * (u + a);
    double v = v_m / m[MS_LOPT];
    double S = opt[MO_AEROBIC];
    double r = m[MS_RSLOW];
    if (opt[MO_BHARGAVA] != 0.0) {
        if (u == 0.0) r = 1.0;
        else {
            double u_st = r * sin(0.5 * MS_PI * u);
            double u_ft = (1.0 - r) * (1.0 - cos(0.5 * MS_PI * u));
            r = u_st / (u_st + u_ft);
        }
    }
    double am_unscaled = 128.0 * (1.0 - r) + 25.0;
    double am = S * pow(A, 0.6) * (lm <= 1.0 ? am_unscaled : (0.4 + 0.6 * fl) * am_unscaled);
    double v_max_ft = m[MS_VMAX];
    double alpha_st = 100.0 / (v_max_ft / 2.5), alpha_ft = 153.0 / v_max_ft;
    double shortening;
    if (v <= 0.0) shortening = S * pow(A, 2.0) * (ms_min(-alpha_st * v, 100.0) * r - alpha_ft * v * (1.0 - r));
    else shortening = S * A * (opt[MO_NEGWORK] != 0.0 ? 4.0 : 0.3) * alpha_st * v;
    if (lm > 1.0) shortening *= fl;
    double mass = m[MS_MASS];
    double force = ms_max(active, 0.0);
    double work = (opt[MO_NEGWORK] != 0.0 || v_m <= 0.0) ? -force * v_m : 0.0;
    work /= mass;
    if (opt[MO_FORBID_NEG] != 0.0 && am + shortening + work < 0.0) shortening -= am + shortening + work;
    double heat = am + shortening;
    if (opt[MO_MIN_HEAT] != 0.0 && heat < 1.0) heat = 1.0;
    return (heat + work) * mass;
}

int muscle_step(int n, const double *prm, const double *opt, const double *u, double *a, double *l_m,
                const double *l_mtu, const double *v_mtu, double h, double *energy_J) {
    (void)v_mtu;  /* a damped fibre's step needs the unit's length alone */
    double total = 0.0;
    for (int k = 0; k < n; k++) {
        const double *m = prm + (long)k * MS_NPARAM;
        if (!(0.0 <= u[k] && u[k] <= 1.0)) return k + 1;
        double a1 = u[k] + (a[k] - u[k]) * exp(-h / m[MS_TAU]);
        double l1 = ms_fibre_step(m, a1, l_m[k], l_mtu[k], h);
        if (isnan(l1)) return k + 1;
        double v_m = (l1 - l_m[k]) / h;
        total += ms_metabolic(m, opt, u[k], a1, l1, v_m);
        a[k] = a1;
        l_m[k] = l1;
    }
    *energy_J = h * total;
    return 0;
}
