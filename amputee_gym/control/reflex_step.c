/* The reflex person's step, compiled (amputee_gym/control/reflex.py, ReflexController).
 *
 * After each solver step it samples the sensory signals, pushes them onto the delay line,
 * reads each signal as its joint level's muscles sense it one neural delay ago, updates each
 * leg's phase (stance while its delayed load exceeds the stance share of body weight; the
 * lean kept at take-off) and writes every muscle's excitation from Geyer & Herr's laws
 * (reflex.py's module docstring). It performs the Python reference's operations in the same
 * order, so that both round alike and a walk is the same bit for bit
 * (tests/test_reflex_step.py); the Python controller stays the reference.
 *
 * Layout (built by ReflexController._compiled_layout):
 *   lay: [nsig, K, lean, lean_rate, leg 0's RL_N words, leg 1's, then per signal RSIG_N
 *         words, then the contact index lists]
 *   dbl: [RG_N gains, the three delays (hip, knee, ankle) [s], RD_N constants, per signal
 *         its scale (a load's: the body weight [N]), then 14 residual excitations
 *         (leg-major, RR_* roles)]
 *   the line: [count, head, t_0 .. t_{K-1}, x_0 .. x_{K-1}] (a ring; head the newest), then
 *   per leg its stance flag and its lean at take-off.
 * reflex_step(advance = 1) writes neural_out and p_out (p_in with the excitations set);
 * advance = 0 only writes the laws' excitations from neural_in into p_out (in place is fine).
 * It returns 0, or 1 for a layout it does not take.
 */

enum { RG_G_SOL, RG_G_SOL_TA, RG_G_TA, RG_L_OFF_TA, RG_G_GAS, RG_G_VAS, RG_K_KNEE_OVEREXT, RG_KNEE_OFF_RAD,
       RG_KP_TRUNK, RG_KD_TRUNK, RG_LEAN_REF_RAD, RG_K_GLU, RG_K_HAM, RG_K_HFL, RG_K_BW, RG_DELTA_S, RG_K_LEAN,
       RG_G_HFL, RG_L_OFF_HFL, RG_G_HAM_HFL, RG_L_OFF_HAM, RG_G_GLU_SWING, RG_G_HAM_SWING, RG_P_SOL, RG_P_TA,
       RG_P_GAS, RG_P_VAS, RG_P_HIP_STANCE, RG_P_HFL_SWING, RG_P_GLU_SWING, RG_P_HAM_SWING, RG_KNEE_LOCK, RG_N };
/* constants after the gains and the delays */
enum { RD_MIN_SPACING, RD_STANCE_LOAD, RD_U_MIN, RD_U_MAX, RD_HAS_RESIDUAL, RD_N };
/* a leg's words: whether it is full (knee and ankle of its own), its signals, its muscles'
 * excitation indices in p (-1 where it has none) */
enum { RL_FULL, RL_F_SOL, RL_F_GAS, RL_L_TA, RL_F_VAS, RL_KNEE, RL_KNEE_RATE, RL_LOAD, RL_X, RL_F_GLU, RL_F_HAM,
       RL_L_HFL, RL_L_HAM, RL_U_SOL, RL_U_TA, RL_U_GAS, RL_U_VAS, RL_U_GLU, RL_U_HAM, RL_U_HFL, RL_N };
/* the residual's roles, in the order of a leg's RL_U_* words */
enum { RR_SOL, RR_TA, RR_GAS, RR_VAS, RR_GLU, RR_HAM, RR_HFL, RR_N };
/* a signal's words: its kind, its joint level (0 hip, 1 knee, 2 ankle), two indices (or a
 * list's offset and length) */
enum { RSIG_KIND, RSIG_LEVEL, RSIG_I, RSIG_J, RSIG_N };
enum { RK_NEG_Q, RK_NEG_QD, RK_RAW_PER, RK_P_PER, RK_Q_DIFF, RK_QD_DIFF, RK_RAW_SUM_PER, RK_Q_MEAN };

#define RX_MAXSIG 64
#define RX_LEGS 2

static double rx_pos(double v) { return v > 0.0 ? v : 0.0; }

static double rx_sense(const int *sig, const int *lists, double scale, const double *raw, const double *q,
                       const double *qd, const double *p) {
    int i = sig[RSIG_I], j = sig[RSIG_J], k;
    double s;
    switch (sig[RSIG_KIND]) {
    case RK_NEG_Q: return -q[i];
    case RK_NEG_QD: return -qd[i];
    case RK_RAW_PER: return raw[i] / scale;
    case RK_P_PER: return p[i] / scale;
    case RK_Q_DIFF: return q[i] - q[j];
    case RK_QD_DIFF: return qd[i] - qd[j];
    case RK_RAW_SUM_PER:  /* Python's sum(...) from 0 */
        s = 0.0;
        for (k = 0; k < j; k++) s += raw[lists[i + k]];
        return s / scale;
    case RK_Q_MEAN:  /* their sum from 0, over their count */
        s = 0.0;
        for (k = 0; k < j; k++) s += q[lists[i + k]];
        return s / (double)j;
    }
    return 0.0;
}

/* signal c of the line as it was at t (DelayLine.at) */
static double rx_at(const double *line, int K, int width, double t, int c) {
    int n = (int)line[0], head = (int)line[1], k;
    const double *times = line + 2, *vals = line + 2 + K;
    int newer = head;
    if (t >= times[newer]) return vals[newer * width + c];
    for (k = 1; k < n; k++) {
        int older = ((head - k) % K + K) % K;
        double t1 = times[newer], t0 = times[older];
        if (t >= t0) {
            double w = (t - t0) / (t1 - t0);
            return (1.0 - w) * vals[older * width + c] + w * vals[newer * width + c];
        }
        newer = older;
    }
    return vals[newer * width + c];
}

static double rx_clip(double v, double lo, double hi) {
    if (!(v >= lo)) return lo;  /* NaN -> lo */
    return hi < v ? hi : v;     /* Python's min(v, hi) */
}

/* the laws (ReflexController.laws) on the delayed signals d and the legs' flags, into p */
static void rx_laws(const int *lay, const double *dbl, const double *d, const double *flags, double *p) {
    const double *g = dbl;
    const double *con = dbl + RG_N + 3;
    const double *res = dbl + RG_N + 3 + RD_N + lay[0];
    const int *legs = lay + 4;
    int has_res = con[RD_HAS_RESIDUAL] != 0.0;
    double umin = con[RD_U_MIN], umax = con[RD_U_MAX];
    int stance[RX_LEGS], a, b, k;
    double u[RX_LEGS][RR_N];
    for (k = 0; k < RX_LEGS; k++) stance[k] = flags[2 * k] != 0.0;
    int dbl_support = stance[0] && stance[1];
    double pd = g[RG_KP_TRUNK] * (d[lay[2]] - g[RG_LEAN_REF_RAD]) + g[RG_KD_TRUNK] * d[lay[3]];
    for (a = 0; a < RX_LEGS; a++) {
        const int *L = legs + a * RL_N, *O;
        b = 1 - a;
        O = legs + b * RL_N;
        int trailing = dbl_support && d[L[RL_X]] < d[O[RL_X]];
        double glu, ham, hfl;
        if (stance[a]) {
            double load = g[RG_K_BW] * d[L[RL_LOAD]];
            glu = g[RG_P_HIP_STANCE] + g[RG_K_GLU] * rx_pos(pd) * load;
            ham = g[RG_P_HIP_STANCE] + g[RG_K_HAM] * rx_pos(pd) * load;
            hfl = g[RG_P_HIP_STANCE] + g[RG_K_HFL] * rx_pos(-pd) * load;
            if (trailing) {
                glu -= g[RG_DELTA_S];
                hfl += g[RG_DELTA_S];
            }
            if (!L[RL_FULL]) {
                glu += g[RG_KNEE_LOCK] * d[L[RL_LOAD]];
                ham += g[RG_KNEE_LOCK] * d[L[RL_LOAD]];
            }
        } else {
            hfl = (g[RG_P_HFL_SWING] + g[RG_K_LEAN] * (flags[2 * a + 1] - g[RG_LEAN_REF_RAD])
                   + g[RG_G_HFL] * rx_pos(d[L[RL_L_HFL]] - g[RG_L_OFF_HFL])
                   - g[RG_G_HAM_HFL] * rx_pos(d[L[RL_L_HAM]] - g[RG_L_OFF_HAM]));
            glu = g[RG_P_GLU_SWING] + g[RG_G_GLU_SWING] * d[L[RL_F_GLU]];
            ham = g[RG_P_HAM_SWING] + g[RG_G_HAM_SWING] * d[L[RL_F_HAM]];
        }
        u[a][RR_GLU] = glu;
        u[a][RR_HAM] = ham;
        u[a][RR_HFL] = hfl;
        if (!L[RL_FULL]) continue;
        double ta_length = g[RG_G_TA] * rx_pos(d[L[RL_L_TA]] - g[RG_L_OFF_TA]);
        if (stance[a]) {
            u[a][RR_SOL] = g[RG_P_SOL] + g[RG_G_SOL] * d[L[RL_F_SOL]];
            u[a][RR_GAS] = g[RG_P_GAS] + g[RG_G_GAS] * d[L[RL_F_GAS]];
            u[a][RR_TA] = g[RG_P_TA] + ta_length - g[RG_G_SOL_TA] * d[L[RL_F_SOL]];
            double overext = d[L[RL_KNEE_RATE]] < 0.0 ? rx_pos(g[RG_KNEE_OFF_RAD] - d[L[RL_KNEE]]) : 0.0;
            double vas = g[RG_P_VAS] + g[RG_G_VAS] * d[L[RL_F_VAS]] - g[RG_K_KNEE_OVEREXT] * overext;
            if (trailing) vas -= g[RG_K_BW] * d[O[RL_LOAD]];
            u[a][RR_VAS] = vas;
        } else {
            u[a][RR_SOL] = g[RG_P_SOL];
            u[a][RR_GAS] = g[RG_P_GAS];
            u[a][RR_VAS] = g[RG_P_VAS];
            u[a][RR_TA] = g[RG_P_TA] + ta_length;
        }
    }
    for (a = 0; a < RX_LEGS; a++) {
        const int *L = legs + a * RL_N;
        for (k = 0; k < RR_N; k++) {
            int i = L[RL_U_SOL + k];
            if (i < 0) continue;
            double v = u[a][k];
            if (has_res) v = v + res[a * RR_N + k];
            p[i] = rx_clip(v, umin, umax);
        }
    }
}

int reflex_step(int advance, double t, const double *raw, const double *q, const double *qd, const double *p_in,
                double *p_out, const double *neural_in, int has_neural, double *neural_out, const int *lay,
                const double *dbl) {
    int nsig = lay[0], K = lay[1], c, k;
    if (nsig < 1 || nsig > RX_MAXSIG || K < 2) return 1;
    const int *sigs = lay + 4 + RX_LEGS * RL_N;
    const int *lists = sigs + RSIG_N * nsig;
    const double *delay = dbl + RG_N;
    const double *con = dbl + RG_N + 3;
    const double *scale = dbl + RG_N + 3 + RD_N;
    int line_size = 2 + K + K * nsig;
    double d[RX_MAXSIG], x[RX_MAXSIG], flags[2 * RX_LEGS];
    const double *line;
    if (!advance) {
        if (!has_neural) return 0;
        for (c = 0; c < nsig; c++) d[c] = rx_at(neural_in, K, nsig, t - delay[sigs[RSIG_N * c + RSIG_LEVEL]], c);
        rx_laws(lay, dbl, d, neural_in + line_size, p_out);
        return 0;
    }
    for (c = 0; c < nsig; c++) x[c] = rx_sense(sigs + RSIG_N * c, lists, scale[c], raw, q, qd, p_in);
    if (!has_neural) {  /* DelayLine.start: the one sample x at t */
        for (k = 0; k < line_size; k++) neural_out[k] = 0.0;
        neural_out[0] = 1.0;
        neural_out[1] = 0.0;
        neural_out[2] = t;
        for (c = 0; c < nsig; c++) neural_out[2 + K + c] = x[c];
        for (k = 0; k < RX_LEGS; k++) {
            const int *L = lay + 4 + k * RL_N;
            flags[2 * k] = x[L[RL_LOAD]] > con[RD_STANCE_LOAD] ? 1.0 : 0.0;
            flags[2 * k + 1] = x[lay[2]];
        }
    } else {  /* DelayLine.push: a sample closer than the spacing to the newest is not kept */
        int n = (int)neural_in[0], head = (int)neural_in[1];
        for (k = 0; k < line_size; k++) neural_out[k] = neural_in[k];
        if (!(t - neural_in[2 + head] < con[RD_MIN_SPACING] * (1.0 - 1e-6))) {
            head = (head + 1) % K;
            neural_out[0] = n + 1 < K ? (double)(n + 1) : (double)K;
            neural_out[1] = (double)head;
            neural_out[2 + head] = t;
            for (c = 0; c < nsig; c++) neural_out[2 + K + head * nsig + c] = x[c];
        }
        for (k = 0; k < 2 * RX_LEGS; k++) flags[k] = neural_in[line_size + k];
    }
    line = neural_out;
    for (c = 0; c < nsig; c++) d[c] = rx_at(line, K, nsig, t - delay[sigs[RSIG_N * c + RSIG_LEVEL]], c);
    for (k = 0; k < RX_LEGS; k++) {
        const int *L = lay + 4 + k * RL_N;
        int now = d[L[RL_LOAD]] > con[RD_STANCE_LOAD];
        if (flags[2 * k] != 0.0 && !now) flags[2 * k + 1] = d[lay[2]];
        flags[2 * k] = now ? 1.0 : 0.0;
    }
    for (k = 0; k < 2 * RX_LEGS; k++) neural_out[line_size + k] = flags[k];
    rx_laws(lay, dbl, d, flags, p_out);  /* p_out: the caller's copy of p_in */
    return 0;
}
