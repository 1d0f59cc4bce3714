/* The control step in C: whole solver steps with the hybrid event logic of
 * amputee_gym/solver/events.py (the same decisions in the same order, the same
 * arithmetic), compiled together with a model's kernels and hht_step.c.
 *
 * Covered: penalty unilateral stops (activation located on the cubic Hermite
 * interpolant, release by re-solving the step with the stop off, physics.md §5), heel
 * strikes (located, foot pinned, plastic impact with the engaged stops held, stops
 * released with the trailing foot), lift-off, scuffs and arming, and the stick-slip
 * contacts (onset re-solved in the touch-down's mode, breakaway and reversal located
 * by Illinois regula falsi, lift). Everything else returns to Python before the
 * solver step that needs it (CT_FALLBACK), with the state as it was at that step's
 * start: a Newton failure that max_cuts halvings of the step do not mend (Python's
 * step then raises its SolverError), event chattering, singular impacts.
 *
 * Buffers (doubles, offsets in amputee_gym/equations/control.py):
 *   desc  the model's event description (CtDesc, parsed per call);
 *   st    the state in and out: [t, steps, sub_target, last_stance_x, scuffs,
 *         impact_loss, penalty_release, have_forces, have_aux, 7 spare] then z, zd,
 *         zdd, lam, g, M, aux, p, ledger (5 + NWORK), feet active, stops active, armed;
 *   ev    events out, CT_EVW doubles each: [t, kind, index, value1, value2];
 *   smp   samples out: per committed sub-step [t, the nrec channels of rec].
 * info out: [whole steps done, Newton iterations, solves, reason, worst residual,
 *   events, samples, step cuts].
 */

#define CT_MAXU 8
#define CT_MAXF 4
#define CT_MAXC 8
#define CT_MAXT 8
#define CT_MAXPIN 3
#define CT_HEAD 16
#define CT_EVW 5
#define NQ (AUX_P / 2)
#define NZ1 (NZ > 0 ? NZ : 1)
#define NM1 (NM > 0 ? NM : 1)
#define NPAR1 (NPAR > 0 ? NPAR : 1)

/* stop reasons */
#define CT_DONE 0
#define CT_HEEL 1       /* returned after a heel strike, mid sub-step (the event's state is st) */
#define CT_FALLBACK 2   /* the sub-step from st needs Python's event logic */
#define CT_FULL 3       /* the event or sample buffer is full (mid sub-step) */

/* event kinds */
enum { EV_CONTACT_ON = 1, EV_SLIP, EV_CONTACT_OFF, EV_STICK, EV_STOP_ON, EV_STOP_OFF, EV_HEEL, EV_RELEASE,
       EV_LIFT_OFF, EV_SCUFF, EV_STEP_CUT };

/* candidate kinds, ranked as the names "contact:breakaway" < "contact:lift" <
 * "contact:onset" < "contact:reversal" < "heel" < "unilateral" sort in events.py */
enum { K_BREAK = 0, K_LIFT, K_ONSET, K_REV, K_HEEL, K_UNI, K_NONE = 99 };

typedef struct {
  int nu, nf, nc, nperm, event_iter, max_cuts;
  double arm_height, min_step, event_tol, dt;
  int perm[NM1];
  int u_pact[CT_MAXU], u_rel[CT_MAXU], u_nt[CT_MAXU], u_tq[CT_MAXU][CT_MAXT];
  double u_sign[CT_MAXU], u_K[CT_MAXU], u_tc[CT_MAXU][CT_MAXT];
  int f_qx[CT_MAXF], f_qy[CT_MAXF], f_npin[CT_MAXF], f_ppar[CT_MAXF][CT_MAXPIN], f_pq[CT_MAXF][CT_MAXPIN];
  int f_nrow[CT_MAXF], f_rows[CT_MAXF][CT_MAXPIN], f_ry[CT_MAXF];
  int c_stick[CT_MAXC], c_dir[CT_MAXC], c_ax[CT_MAXC], c_ay[CT_MAXC], c_x[CT_MAXC], c_y[CT_MAXC];
  int c_delta[CT_MAXC], c_drate[CT_MAXC], c_slip[CT_MAXC], c_margin[CT_MAXC], c_ft[CT_MAXC];
} CtDesc;

#define CT_UW (5 + 2 * CT_MAXT)
#define CT_FW (3 + 2 * CT_MAXPIN + 1 + CT_MAXPIN + 1)
#define CT_CW 11

static void ct_parse(const double *x, CtDesc *d) {
  d->nu = (int)x[0]; d->nf = (int)x[1]; d->nc = (int)x[2]; d->nperm = (int)x[3];
  d->arm_height = x[4]; d->min_step = x[5]; d->event_tol = x[6]; d->event_iter = (int)x[7]; d->dt = x[8];
  d->max_cuts = (int)x[9];
  const double *o = x + CT_HEAD;
  for (int i = 0; i < d->nperm; i++) d->perm[i] = (int)o[i];
  o += d->nperm;
  for (int k = 0; k < d->nu; k++, o += CT_UW) {
    d->u_pact[k] = (int)o[0]; d->u_rel[k] = (int)o[1]; d->u_sign[k] = o[2]; d->u_K[k] = o[3];
    d->u_nt[k] = (int)o[4];
    for (int j = 0; j < d->u_nt[k]; j++) { d->u_tq[k][j] = (int)o[5 + 2 * j]; d->u_tc[k][j] = o[6 + 2 * j]; }
  }
  for (int f = 0; f < d->nf; f++, o += CT_FW) {
    d->f_qx[f] = (int)o[0]; d->f_qy[f] = (int)o[1]; d->f_npin[f] = (int)o[2];
    for (int j = 0; j < d->f_npin[f]; j++) { d->f_ppar[f][j] = (int)o[3 + 2 * j]; d->f_pq[f][j] = (int)o[4 + 2 * j]; }
    const double *r = o + 3 + 2 * CT_MAXPIN;
    d->f_nrow[f] = (int)r[0];
    for (int j = 0; j < d->f_nrow[f]; j++) d->f_rows[f][j] = (int)r[1 + j];
    d->f_ry[f] = (int)r[1 + CT_MAXPIN];
  }
  for (int c = 0; c < d->nc; c++, o += CT_CW) {
    d->c_stick[c] = (int)o[0]; d->c_dir[c] = (int)o[1]; d->c_ax[c] = (int)o[2]; d->c_ay[c] = (int)o[3];
    d->c_x[c] = (int)o[4]; d->c_y[c] = (int)o[5]; d->c_delta[c] = (int)o[6]; d->c_drate[c] = (int)o[7];
    d->c_slip[c] = (int)o[8]; d->c_margin[c] = (int)o[9]; d->c_ft[c] = (int)o[10];
  }
}

typedef struct {
  double t;
  int steps;
  double z[NZ1], zd[NZ1], zdd[NZ1], lam[NM1], g[NZ1], M[NZ * NZ > 0 ? NZ * NZ : 1], aux[NAUX], p[NPAR1];
  double led[5 + NWORK];
  double impact_loss, penalty_release, last_stance_x;
  int scuffs;
  int afoot[CT_MAXF], auni[CT_MAXU], armed[CT_MAXF];
  int have_forces, have_aux;
} CState;

#define CT_OZ CT_HEAD
#define CT_OZD (CT_OZ + NZ)
#define CT_OZDD (CT_OZD + NZ)
#define CT_OLAM (CT_OZDD + NZ)
#define CT_OG (CT_OLAM + NM)
#define CT_OM (CT_OG + NZ)
#define CT_OAUX (CT_OM + NZ * NZ)
#define CT_OP (CT_OAUX + NAUX)
#define CT_OLED (CT_OP + NPAR)
#define CT_OFLAGS (CT_OLED + 5 + NWORK)
#define CT_SIZE (CT_OFLAGS + CT_MAXF + CT_MAXU + CT_MAXF)

static void ct_load(const double *b, CState *s) {
  s->t = b[0]; s->steps = (int)b[1]; s->last_stance_x = b[3]; s->scuffs = (int)b[4];
  s->impact_loss = b[5]; s->penalty_release = b[6]; s->have_forces = b[7] != 0.0; s->have_aux = b[8] != 0.0;
  memcpy(s->z, b + CT_OZ, sizeof(double) * NZ); memcpy(s->zd, b + CT_OZD, sizeof(double) * NZ);
  memcpy(s->zdd, b + CT_OZDD, sizeof(double) * NZ); memcpy(s->lam, b + CT_OLAM, sizeof(double) * NM);
  memcpy(s->g, b + CT_OG, sizeof(double) * NZ); memcpy(s->M, b + CT_OM, sizeof(double) * NZ * NZ);
  memcpy(s->aux, b + CT_OAUX, sizeof(double) * NAUX); memcpy(s->p, b + CT_OP, sizeof(double) * NPAR);
  memcpy(s->led, b + CT_OLED, sizeof(double) * (5 + NWORK));
  const double *fl = b + CT_OFLAGS;
  for (int i = 0; i < CT_MAXF; i++) { s->afoot[i] = fl[i] != 0.0; s->armed[i] = fl[CT_MAXF + CT_MAXU + i] != 0.0; }
  for (int i = 0; i < CT_MAXU; i++) s->auni[i] = fl[CT_MAXF + i] != 0.0;
}

static void ct_store(const CState *s, double *b) {
  b[0] = s->t; b[1] = s->steps; b[3] = s->last_stance_x; b[4] = s->scuffs;
  b[5] = s->impact_loss; b[6] = s->penalty_release; b[7] = s->have_forces; b[8] = s->have_aux;
  memcpy(b + CT_OZ, s->z, sizeof(double) * NZ); memcpy(b + CT_OZD, s->zd, sizeof(double) * NZ);
  memcpy(b + CT_OZDD, s->zdd, sizeof(double) * NZ); memcpy(b + CT_OLAM, s->lam, sizeof(double) * NM);
  memcpy(b + CT_OG, s->g, sizeof(double) * NZ); memcpy(b + CT_OM, s->M, sizeof(double) * NZ * NZ);
  memcpy(b + CT_OAUX, s->aux, sizeof(double) * NAUX); memcpy(b + CT_OP, s->p, sizeof(double) * NPAR);
  memcpy(b + CT_OLED, s->led, sizeof(double) * (5 + NWORK));
  double *fl = b + CT_OFLAGS;
  for (int i = 0; i < CT_MAXF; i++) { fl[i] = s->afoot[i]; fl[CT_MAXF + CT_MAXU + i] = s->armed[i]; }
  for (int i = 0; i < CT_MAXU; i++) fl[CT_MAXF + i] = s->auni[i];
}

typedef struct {
  const CtDesc *d;
  double set[9];      /* hht_core's settings (h set per solve) */
  double *work;
  Factors *F;
  int have_lu;
  double *ev; int nev, maxev;
  const int *rec; int nrec; double *smp; int nsmp, maxsmp;
  long iters, solves, cuts;
  double worst;
  int heel;           /* a heel strike was handled in the current sub-step iteration */
  int overflow;       /* the event or sample buffer ran out within the current sub-step */
} Ctx;

static void ct_event(Ctx *c, double t, int kind, int idx, double v1, double v2) {
  if (c->nev >= c->maxev) { c->overflow = 1; return; }  /* the sub-step is then handed to Python */
  double *e = c->ev + CT_EVW * c->nev++;
  e[0] = t; e[1] = kind; e[2] = idx; e[3] = v1; e[4] = v2;
}

/* the rows in force: the permanent ones and the active feet's pins, ascending
 * (CompiledSystem.rows_for) */
static int ct_rows(const CtDesc *d, const CState *s, int *rows) {
  int na = 0;
  for (int i = 0; i < d->nperm; i++) rows[na++] = d->perm[i];
  for (int f = 0; f < d->nf; f++)
    if (s->afoot[f]) for (int j = 0; j < d->f_nrow[f]; j++) rows[na++] = d->f_rows[f][j];
  for (int i = 1; i < na; i++) {
    int v = rows[i], j = i - 1;
    while (j >= 0 && rows[j] > v) { rows[j + 1] = rows[j]; j--; }
    rows[j + 1] = v;
  }
  return na;
}

static void ct_copy(CState *dst, const CState *src) { memcpy(dst, src, sizeof(CState)); }

/* State.copy(): the cache left behind */
static void ct_copy_nocache(CState *dst, const CState *src) {
  ct_copy(dst, src);
  dst->have_forces = 0;
  dst->have_aux = 0;
}

static void ct_ensure_aux(CState *s) {
  if (!s->have_aux) { aux(s->z, s->zd, s->p, s->aux); s->have_aux = 1; }
}

static void ct_ensure_forces(Ctx *c, CState *s) {
  if (!s->have_forces) {
    double a[NAUX];
    state_forces(s->z, s->zd, s->zdd, s->lam, s->p, s->g, s->M, a, c->work);
    if (!s->have_aux) { memcpy(s->aux, a, sizeof(double) * NAUX); s->have_aux = 1; }
    s->have_forces = 1;
  }
}

/* Simulator._trial and _finish_trial: one HHT step of h [s] from s into s1, with the
 * energy ledger; carry: the factors of the last step may be reused (simplified
 * Newton, as hht_run carries them). Returns hht_core's code. */
static int ct_trial(Ctx *c, CState *s, double h, CState *s1, int carry) {
  int rows[NM1], na = ct_rows(c->d, s, rows);
  double a[NZ1], lam1[NM1], oi[2];
  ct_ensure_forces(c, s);
  ct_ensure_aux(s);
  for (int i = 0; i < NZ; i++) a[i] = s->zdd[i];
  for (int k = 0; k < NM; k++) lam1[k] = 0.0;
  for (int k = 0; k < na; k++) lam1[rows[k]] = s->lam[rows[k]];
  c->set[0] = h;
  int have = carry ? c->have_lu : 0;
  int code = hht_core(s->z, s->zd, s->zdd, s->g, s->M, s->p, rows, na, c->set, s1->z, s1->zd, a, lam1, s1->g,
                      s1->M, oi, s1->aux, c->work, c->F, &have);
  c->have_lu = carry ? have : 0;
  if (code != 0) return code;
  c->iters += (long)oi[0];
  c->solves += 1;
  if (oi[1] > c->worst) c->worst = oi[1];
  memcpy(s1->zdd, a, sizeof(double) * NZ);
  memcpy(s1->lam, lam1, sizeof(double) * NM);
  memcpy(s1->p, s->p, sizeof(double) * NPAR);
  s1->t = s->t + h;
  s1->steps = s->steps + 1;
  s1->impact_loss = s->impact_loss;
  s1->penalty_release = s->penalty_release;
  s1->last_stance_x = s->last_stance_x;
  s1->scuffs = s->scuffs;
  memcpy(s1->afoot, s->afoot, sizeof(s->afoot));
  memcpy(s1->auni, s->auni, sizeof(s->auni));
  memcpy(s1->armed, s->armed, sizeof(s->armed));
  s1->have_forces = 1;
  s1->have_aux = 1;
  /* the ledger by the trapezoidal rule, as Simulator._finish_trial */
  const double *a0 = s->aux, *a1 = s1->aux;
  const int iP = AUX_P;
  memcpy(s1->led, s->led, sizeof(double) * (5 + NWORK));
  s1->led[0] += 0.5 * h * (a0[iP + 1] + a1[iP + 1]);
  const double wa = 0.5 * h * (a0[iP + 2] + a1[iP + 2]);
  s1->led[1] += wa;
  s1->led[2] += 0.5 * h * (a0[iP + 3] + a1[iP + 3]);
  if (wa > 0.0) s1->led[3] += wa;
  if (AUX_FRIC >= 0) s1->led[4] += 0.5 * h * (a0[AUX_FRIC] + a1[AUX_FRIC]);
  for (int j = 0; j < NWORK; j++) {
    const double wj = 0.5 * h * (a0[WORK_AUX[j]] + a1[WORK_AUX[j]]);
    if (wj > 0.0) s1->led[5 + j] += wj;
  }
  return 0;
}

/* Simulator._solve_cut: a converged step from s of h [s] or less, halved on each
 * failure up to max_cuts times (each cut logged, as Python's); *h_used: the length
 * taken. Nonzero when the last cut failed too (Python's step then raises). */
static int ct_solve_cut(Ctx *c, CState *s, double h, CState *s1, int carry, double *h_used) {
  int cuts = 0;
  for (;;) {
    const int code = ct_trial(c, s, h, s1, carry);
    if (code == 0) { *h_used = h; return 0; }
    if (cuts >= c->d->max_cuts) return 1;
    cuts++;
    c->cuts++;
    ct_event(c, s->t, EV_STEP_CUT, code, h / 2, 0.0);
    h /= 2;
    carry = 0;
  }
}

/* x <- K^{-1} x for the saddle matrix K (n x n, row-major; destroyed); 1 if singular */
static int ct_solve_dense(int n, double *K, double *x) {
  static __thread Factors F;
  if (lu_factor(n, K, &F)) return 1;
  lu_apply(&F, x);
  return 0;
}

/* K (nt x nt, row-major, nt = NZ + rows) <- [M B_r^T; B_r 0] over the rows `rows`, the
 * rest of K zero; further rows past them are the caller's to fill */
static void ct_saddle(double *K, int nt, const double *M, const double *B, const int *rows, int na) {
  const int n = NZ;
  for (int i = 0; i < nt * nt; i++) K[i] = 0.0;
  for (int i = 0; i < n; i++) for (int j = 0; j < n; j++) K[i * nt + j] = M[i * NZ + j];
  for (int k = 0; k < na; k++) for (int j = 0; j < n; j++) {
    const double v = B[rows[k] * NZ + j];
    K[(n + k) * nt + j] = v;
    K[j * nt + n + k] = v;
  }
}

/* ½ zdᵀ M zd [J], summed as numpy's (zd @ M) @ zd */
static double ct_kinetic(const double *M, const double *zd) {
  double T = 0.0;
  for (int i = 0; i < NZ; i++) {
    double r = 0.0;
    for (int j = 0; j < NZ; j++) r += zd[j] * M[j * NZ + i];
    T += r * zd[i];
  }
  return 0.5 * T;
}

/* start.consistent_accelerations: [M B^T; B 0][zdd; lam] = [-f; -Bdot zd] on the rows
 * in force, Bdot zd by a central difference of B along zd; then the aux (_reconsistent) */
static int ct_reconsistent(Ctx *c, CState *s) {
  int rows[NM1], na = ct_rows(c->d, s, rows);
  const int n = NZ, nt = NZ + na;
  double zero[NZ1], lam0[NM1], gam[NM1], zp[NZ1];
  static __thread double K[(NZ + NM) * (NZ + NM) > 0 ? (NZ + NM) * (NZ + NM) : 1];
  double x[NZ + NM > 0 ? NZ + NM : 1];
  double Bp[NM * NZ > 0 ? NM * NZ : 1];
  double *out = c->work;
  const double *M = out, *f = out + NZ * NZ, *B = out + 4 * NZ * NZ + NZ + NM;
  for (int i = 0; i < NZ; i++) zero[i] = 0.0;
  for (int k = 0; k < NM; k++) lam0[k] = 0.0;
  for (int k = 0; k < na; k++) gam[k] = 0.0;
  if (na) {
    double mx = 0.0;
    for (int i = 0; i < NZ; i++) if (fabs(s->zd[i]) > mx) mx = fabs(s->zd[i]);
    const double eps = 1e-6 / (mx > 1.0 ? mx : 1.0);
    for (int i = 0; i < NZ; i++) zp[i] = s->z[i] + eps * s->zd[i];
    dyn(zp, zero, zero, lam0, s->p, out);
    for (int k = 0; k < na; k++) for (int j = 0; j < NZ; j++) Bp[k * NZ + j] = B[rows[k] * NZ + j];
    for (int i = 0; i < NZ; i++) zp[i] = s->z[i] - eps * s->zd[i];
    dyn(zp, zero, zero, lam0, s->p, out);
    for (int k = 0; k < na; k++) {
      double acc = 0.0;
      for (int j = 0; j < NZ; j++) acc += ((Bp[k * NZ + j] - B[rows[k] * NZ + j]) / (2 * eps)) * s->zd[j];
      gam[k] = acc;
    }
  }
  dyn(s->z, s->zd, zero, lam0, s->p, out);
  ct_saddle(K, nt, M, B, rows, na);
  for (int i = 0; i < n; i++) x[i] = -f[i];
  for (int k = 0; k < na; k++) x[n + k] = -gam[k];
  if (ct_solve_dense(nt, K, x)) return 1;
  for (int i = 0; i < n; i++) s->zdd[i] = x[i];
  for (int k = 0; k < NM; k++) s->lam[k] = 0.0;
  for (int k = 0; k < na; k++) s->lam[rows[k]] = x[n + k];
  s->have_forces = 0;
  aux(s->z, s->zd, s->p, s->aux);
  s->have_aux = 1;
  return 0;
}

/* events.hermite_root */
static double ct_hermite_root(double lo, double hi, double flo, double dlo, double fhi, double dhi) {
  const double L = hi - lo;
  if (L <= 0) return hi;
  const double a = flo, b = fhi, ma = dlo * L, mb = dhi * L, d = b - a;
  if (fabs(ma - d) <= 1e-12 * fabs(d) && fabs(mb - d) <= 1e-12 * fabs(d))
    return lo + (a != b ? a / (a - b) : 0.5) * L;
  const double c0 = a, c1 = ma, c2 = 3 * (b - a) - 2 * ma - mb, c3 = 2 * (a - b) + ma + mb;
  double ul = 0.0, uh = 1.0, u = a != b ? a / (a - b) : 0.5;
  for (int it = 0; it < 60; it++) {
    const double pu = c0 + u * (c1 + u * (c2 + u * c3));
    if (pu < 0) ul = u; else uh = u;
    const double dp = c1 + u * (2 * c2 + 3 * u * c3);
    double un = dp != 0 ? u - pu / dp : -1.0;
    if (!(ul < un && un < uh)) un = 0.5 * (ul + uh);
    if (fabs(un - u) < 1e-14 || uh - ul < 1e-14) { u = un; break; }
    u = un;
  }
  return lo + u * L;
}

/* event functions f(aux) (f < 0 before the event) and their rates */
enum { F_UNI, F_FOOT, F_BREAK, F_REV, F_ONSET };

static int ct_fn(const CtDesc *d, int kind, int k, double dir, const double *a, double *f, double *df) {
  switch (kind) {
    case F_UNI: { const double sg = -d->u_sign[k]; *f = sg * a[AUX_H + k]; *df = sg * a[AUX_H + d->nu + k]; return 1; }
    case F_FOOT: *f = -a[d->f_qy[k]]; *df = -a[NQ + d->f_qy[k]]; return 1;
    case F_BREAK: *f = a[d->c_margin[k]]; *df = 0.0; return 0;
    case F_REV: *f = -dir * a[d->c_slip[k]]; *df = 0.0; return 0;
    default: *f = a[d->c_delta[k]]; *df = a[d->c_drate[k]]; return 1;
  }
}

/* EventHandling._locate: the step from s redone to the zero of an event function;
 * the last solved state in *best. Returns nonzero when a solve failed. */
static int ct_locate(Ctx *c, CState *s, double h, int kind, int k, double tol, const double *a1, CState *best) {
  const CtDesc *d = c->d;
  const double dir = (kind == F_REV) ? s->p[d->c_dir[k]] : 0.0;
  double lo = 0.0, hi = h, flo, dlo, fhi, dhi;
  int rated = ct_fn(d, kind, k, dir, s->aux, &flo, &dlo);
  ct_fn(d, kind, k, dir, a1, &fhi, &dhi);
  const int secant_only = !rated;
  int kept = 0, found = 0;
  for (int it = 0; it < d->event_iter; it++) {
    double tm;
    if (secant_only) tm = lo + (hi - lo) * (flo != fhi ? flo / (flo - fhi) : 0.5);
    else tm = ct_hermite_root(lo, hi, flo, dlo, fhi, dhi);
    if (hi - lo > 1e-14) {
      const double lo_m = lo + 1e-6 * (hi - lo), hi_m = hi - 1e-6 * (hi - lo);
      double v = lo_m > tm ? lo_m : tm;   /* Python's max(tm, lo_m) */
      tm = hi_m < v ? hi_m : v;           /* min(v, hi_m) */
    } else {
      tm = hi;
    }
    if (ct_solve_cut(c, s, tm, best, 0, &tm)) return 1;
    found = 1;
    double fm, dm;
    ct_fn(d, kind, k, dir, best->aux, &fm, &dm);
    if (fabs(fm) <= tol) break;
    if (fm < 0) {
      lo = tm; flo = fm; dlo = dm;
      if (secant_only && kept == 1) fhi *= 0.5;
      kept = 1;
    } else {
      hi = tm; fhi = fm; dhi = dm;
      if (secant_only && kept == -1) flo *= 0.5;
      kept = -1;
    }
    if (hi - lo < 1e-13) break;
  }
  return found ? 0 : 1;
}

/* StickSlip.slide / stick / touch_down */
static void ct_slide(const CtDesc *d, int k, double *p, double direction) {
  p[d->c_stick[k]] = 0.0;
  p[d->c_dir[k]] = direction >= 0 ? 1.0 : -1.0;
}

static void ct_stick(const CtDesc *d, int k, double *p, const double *q) {
  p[d->c_stick[k]] = 1.0;
  p[d->c_ax[k]] = q[d->c_x[k]];
  p[d->c_ay[k]] = q[d->c_y[k]];
}

static void ct_touch_down(const CtDesc *d, int k, double *p, const double *a) {
  const double v = a[d->c_slip[k]];
  if (v == 0.0) ct_stick(d, k, p, a); else ct_slide(d, k, p, v);
}

/* StickSlip.check (every onset off): the switch due from a0 to a1, its linear
 * estimate of the step fraction in *frac */
static int ct_contact_check(const CtDesc *d, int k, const double *p, const double *a0, const double *a1,
                            double *frac) {
  const int stick = p[d->c_stick[k]] != 0.0;
  const double dir = p[d->c_dir[k]];
  const double d0 = a0[d->c_delta[k]], d1 = a1[d->c_delta[k]];
  if (d0 <= 0.0 && 0.0 < d1) {
    const double v = a0[d->c_slip[k]];
    const int changes = v == 0.0 ? !stick : (stick || dir * v < 0.0);
    if (changes) { *frac = d0 / (d0 - d1); return K_ONSET; }
  }
  if (stick && a1[d->c_margin[k]] > 0.0) {
    const double m0 = a0[d->c_margin[k]], m1 = a1[d->c_margin[k]];
    *frac = m0 < 0 ? m0 / (m0 - m1) : 0.0;
    return K_BREAK;
  }
  if (stick && d1 <= 0.0) { *frac = 1.0; return K_LIFT; }
  if (!stick && d0 > 0.0 && d1 > 0.0 && dir * a1[d->c_slip[k]] < 0.0) {
    const double v0 = -dir * a0[d->c_slip[k]], v1 = -dir * a1[d->c_slip[k]];
    *frac = v0 < 0 ? v0 / (v0 - v1) : 0.0;
    return K_REV;
  }
  return K_NONE;
}

/* EventHandling._switch_contact */
static int ct_switch_contact(Ctx *c, CState *s, CState *s1, double h, int k, int kind, const int *armed,
                             int scuffs, CState *out) {
  const CtDesc *d = c->d;
  CState se;
  if (kind == K_LIFT) {
    ct_copy(&se, s1);
    se.have_forces = 0;
  } else {
    const double tol = kind == K_BREAK ? 1e-7 : (kind == K_REV ? 1e-6 : d->event_tol);
    if (ct_locate(c, s, h, kind == K_BREAK ? F_BREAK : (kind == K_REV ? F_REV : F_ONSET), k, tol, s1->aux, &se))
      return 1;
  }
  const double *a = se.aux;
  ct_copy_nocache(out, &se);
  memcpy(out->armed, armed, sizeof(out->armed));
  out->scuffs = scuffs;
  if (kind == K_BREAK || kind == K_LIFT) {
    const double ft = a[d->c_ft[k]];
    ct_slide(d, k, out->p, (kind == K_BREAK && ft != 0.0) ? -ft : a[d->c_slip[k]]);
    ct_event(c, out->t, kind == K_BREAK ? EV_SLIP : EV_CONTACT_OFF, k, ft, 0.0);
  } else if (kind == K_REV) {
    ct_stick(d, k, out->p, a);
    ct_event(c, out->t, EV_STICK, k, a[d->c_x[k]], 0.0);
  } else {
    ct_touch_down(d, k, out->p, a);
    ct_event(c, out->t, EV_CONTACT_ON, k, a[d->c_x[k]], 1.0);
  }
  return ct_reconsistent(c, out);
}

/* EventHandling.impact and heel_strike */
static int ct_heel_strike(Ctx *c, CState *se, int foot, CState *s) {
  const CtDesc *d = c->d;
  double q[NAUX];
  ct_copy_nocache(s, se);
  aux(s->z, s->zd, s->p, q);  /* positions: the first NQ entries */
  for (int j = 0; j < d->f_npin[foot]; j++) s->p[d->f_ppar[foot][j]] = q[d->f_pq[foot][j]];
  for (int f = 0; f < d->nf; f++) { s->armed[f] = 0; }
  s->last_stance_x = q[d->f_qx[foot]];
  /* the impact over the new active set, the engaged stops held */
  int engaged[CT_MAXU], ne = 0;
  for (int k = 0; k < d->nu; k++) if (s->auni[k]) engaged[ne++] = k;
  for (int f = 0; f < d->nf; f++) s->afoot[f] = (f == foot);
  int rows[NM1], na = ct_rows(d, s, rows);
  const int n = NZ, nb = na + ne, nt = NZ + nb;
  if (nt > NT) return 1;  /* more rows than the factors hold: Python's impact takes it */
  double zero[NZ1], lam0[NM1];
  for (int i = 0; i < NZ; i++) zero[i] = 0.0;
  for (int k = 0; k < NM; k++) lam0[k] = 0.0;
  double *out = c->work;
  const double *M = out, *B = out + 4 * NZ * NZ + NZ + NM;
  dyn(s->z, zero, zero, lam0, s->p, out);
  const double Tm = ct_kinetic(M, s->zd);
  static __thread double K[NT * NT > 0 ? NT * NT : 1];
  double x[NT > 0 ? NT : 1], Phi[NQ * NZ > 0 ? NQ * NZ : 1];
  ct_saddle(K, nt, M, B, rows, na);
  if (ne) {
    phi(s->z, s->p, Phi);
    for (int e = 0; e < ne; e++) {
      const int k = engaged[e];
      double cq[NQ > 0 ? NQ : 1];
      for (int i = 0; i < NQ; i++) cq[i] = 0.0;
      for (int j = 0; j < d->u_nt[k]; j++) cq[d->u_tq[k][j]] += d->u_tc[k][j];
      for (int j = 0; j < n; j++) {
        double v = 0.0;
        for (int i = 0; i < NQ; i++) v += cq[i] * Phi[i * NZ + j];
        K[(n + na + e) * nt + j] = v;
        K[j * nt + n + na + e] = v;
      }
    }
  }
  for (int i = 0; i < n; i++) {
    double r = 0.0;
    for (int j = 0; j < n; j++) r += M[i * NZ + j] * s->zd[j];
    x[i] = r;
  }
  for (int k = 0; k < nb; k++) x[n + k] = 0.0;
  double Mk[NZ * NZ > 0 ? NZ * NZ : 1];
  memcpy(Mk, M, sizeof(double) * NZ * NZ);
  if (ct_solve_dense(nt, K, x)) return 1;
  const double Tp = ct_kinetic(Mk, x);
  for (int i = 0; i < n; i++) s->zd[i] = x[i];
  const double loss = Tm - Tp;
  s->impact_loss += loss;
  if (ct_reconsistent(c, s)) return 1;
  /* stops released with the trailing feet */
  int released[CT_MAXU], any = 0;
  for (int k = 0; k < d->nu; k++) {
    const int r = d->u_rel[k];
    released[k] = r >= 0 && r != foot && s->auni[k];
    if (released[k]) {
      s->auni[k] = 0;
      s->p[d->u_pact[k]] = 0.0;
      any = 1;
    }
  }
  if (any) {
    if (ct_reconsistent(c, s)) return 1;
    for (int k = 0; k < d->nu; k++) if (released[k]) ct_event(c, s->t, EV_RELEASE, k, 0.0, 0.0);
  }
  ct_event(c, s->t, EV_HEEL, foot, q[d->f_qx[foot]], loss);
  c->heel = 1;
  return 0;
}

/* EventHandling._end_of_step_checks */
static int ct_end_checks(Ctx *c, CState *s, CState *s1, double h, CState *out) {
  const CtDesc *d = c->d;
  const double *a0 = s->aux, *a1 = s1->aux;
  for (int k = 0; k < d->nu; k++) {
    if (!s->auni[k]) continue;
    const double H0 = a0[AUX_H + k], H1 = a1[AUX_H + k];
    if (H0 * H1 < 0 || -d->u_sign[k] * H1 <= 0) {
      CState off;
      ct_copy_nocache(&off, s);
      off.auni[k] = 0;
      off.p[d->u_pact[k]] = 0.0;
      ct_ensure_aux(&off);
      double h_off;
      if (ct_solve_cut(c, &off, h, out, 0, &h_off)) return 1;
      if (-d->u_sign[k] * out->aux[AUX_H + k] > 0) continue;
      const double released = 0.5 * d->u_K[k] * (H0 * H0);
      out->penalty_release += released;
      ct_event(c, out->t, EV_STOP_OFF, k, released, 0.0);
      return 0;
    }
  }
  for (int f = 0; f < d->nf; f++) {
    if (!s1->afoot[f]) continue;
    const int ry = d->f_ry[f];
    if (ry >= 0 && s1->lam[ry] > 0 && s->lam[ry] > 0) {
      ct_copy(out, s1);
      out->have_forces = 0;
      out->afoot[f] = 0;
      for (int j = 0; j < d->f_nrow[f]; j++) out->lam[d->f_rows[f][j]] = 0.0;
      ct_event(c, out->t, EV_LIFT_OFF, f, -s1->lam[ry], 0.0);
      return ct_reconsistent(c, out);
    }
  }
  ct_copy(out, s1);
  return 0;
}

/* EventHandling._handle_events: the state that follows s over the trial step s1 of h [s] */
static int ct_handle(Ctx *c, CState *s, CState *s1, double h, CState *out, int depth) {
  const CtDesc *d = c->d;
  if (depth > 64) return 1;
  const double *a0 = s->aux, *a1 = s1->aux;
  int sw[CT_MAXC];
  double frac[CT_MAXC];
  int any_onset = 0;
  for (int k = 0; k < d->nc; k++) {
    sw[k] = ct_contact_check(d, k, s->p, a0, a1, &frac[k]);
    if (sw[k] == K_ONSET) any_onset = 1;
  }
  if (any_onset) {
    /* solve the step again with the touching contacts sliding the way they move */
    CState s2, s3;
    ct_copy_nocache(&s2, s);
    for (int k = 0; k < d->nc; k++) {
      if (sw[k] != K_ONSET) continue;
      ct_touch_down(d, k, s2.p, a0);
      ct_event(c, s->t + frac[k] * h, EV_CONTACT_ON, k, a0[d->c_x[k]], 0.0);
    }
    ct_ensure_aux(&s2);
    double h3;
    if (ct_solve_cut(c, &s2, h, &s3, 0, &h3)) return 1;
    return ct_handle(c, &s2, &s3, h3, out, depth + 1);
  }
  int armed[CT_MAXF];
  memcpy(armed, s->armed, sizeof(armed));
  int scuffs = s->scuffs;
  double bf = 0.0;
  int bk = K_NONE, bi = -1;
#define CT_CAND(F, K, I) do { double f_ = (F); int k_ = (K), i_ = (I); \
    if (bk == K_NONE || f_ < bf || (f_ == bf && (k_ < bk || (k_ == bk && i_ < bi)))) { bf = f_; bk = k_; bi = i_; } \
  } while (0)
  for (int k = 0; k < d->nc; k++) if (sw[k] != K_NONE) CT_CAND(frac[k], sw[k], k);
  for (int k = 0; k < d->nu; k++) {
    if (s->auni[k]) continue;
    const double v0 = -d->u_sign[k] * a0[AUX_H + k], v1 = -d->u_sign[k] * a1[AUX_H + k];
    if (v0 <= 0 && 0 < v1) CT_CAND(v0 / (v0 - v1), K_UNI, k);
  }
  double stance_x = 0.0;
  int have_stance = 0;
  for (int f = 0; f < d->nf; f++) {
    if (!s->afoot[f]) continue;
    const double x = a1[d->f_qx[f]];
    if (!have_stance || x > stance_x) stance_x = x;
    have_stance = 1;
  }
  if (!have_stance) stance_x = s->last_stance_x;
  for (int f = 0; f < d->nf; f++) {
    if (s->afoot[f]) continue;
    const int iy = d->f_qy[f], ix = d->f_qx[f];
    const double y0 = a0[iy], y1 = a1[iy];
    if (y1 > d->arm_height && !armed[f]) armed[f] = 1;
    if (y0 >= 0 && 0 > y1) {
      const int ahead = a1[ix] - stance_x >= d->min_step;
      if (a1[NQ + iy] < 0 && ahead && armed[f]) CT_CAND(y0 / (y0 - y1), K_HEEL, f);
      else { scuffs += 1; ct_event(c, s1->t, EV_SCUFF, f, a1[ix], 0.0); }
    }
  }
#undef CT_CAND
  if (bk != K_NONE) {
    if (bk <= K_REV) return ct_switch_contact(c, s, s1, h, bi, bk, armed, scuffs, out);
    CState se;
    if (ct_locate(c, s, h, bk == K_UNI ? F_UNI : F_FOOT, bi, d->event_tol, a1, &se)) return 1;
    memcpy(se.armed, armed, sizeof(armed));
    se.scuffs = scuffs;
    if (bk == K_UNI) {
      ct_copy_nocache(out, &se);
      out->auni[bi] = 1;
      out->p[d->u_pact[bi]] = 1.0;
      ct_event(c, out->t, EV_STOP_ON, bi, 0.0, 0.0);
      return ct_reconsistent(c, out);
    }
    return ct_heel_strike(c, &se, bi, out);
  }
  memcpy(s1->armed, armed, sizeof(armed));
  s1->scuffs = scuffs;
  if (ct_end_checks(c, s, s1, h, out)) return 1;
  memcpy(out->armed, armed, sizeof(armed));
  out->scuffs = scuffs;
  return 0;
}

static void ct_sample(Ctx *c, CState *s) {
  if (!c->nrec) return;
  if (c->nsmp >= c->maxsmp) { c->overflow = 1; return; }
  ct_ensure_aux(s);
  double *o = c->smp + (long)c->nsmp++ * (c->nrec + 1);
  o[0] = s->t;
  for (int j = 0; j < c->nrec; j++) {
    const int r = c->rec[j];
    o[1 + j] = r < NAUX ? s->aux[r] : s->lam[r - NAUX];
  }
}

/* Up to n_steps solver steps of desc's dt (Simulator.step's sub-step loop each). */
int control_run(int n_steps, const double *desc, const double *settings, double *st, double *ev, int maxev,
                const int *rec, int nrec, double *smp, int maxsmp, double *info, double *work) {
  static __thread CtDesc D;
  static __thread Factors F;
  static __thread CState S[3];
  ct_parse(desc, &D);
  Ctx c;
  c.d = &D;
  memcpy(c.set, settings, sizeof(double) * 9);
  c.work = work; c.F = &F; c.have_lu = 0;
  c.ev = ev; c.nev = 0; c.maxev = maxev;
  c.rec = rec; c.nrec = nrec; c.smp = smp; c.nsmp = 0; c.maxsmp = maxsmp;
  c.iters = 0; c.solves = 0; c.cuts = 0; c.worst = 0.0; c.heel = 0; c.overflow = 0;
  CState *s = &S[0], *s1 = &S[1], *nx = &S[2];
  ct_load(st, s);
  double sub_target = st[2];
  int mid = isfinite(sub_target);
  int done = 0, reason = CT_DONE;
  const double dt = D.dt;
  while (done < n_steps) {
    const double target = mid ? sub_target : s->t + dt;
    const int start_steps = mid ? (int)st[1] : s->steps;
    /* room for a sub-step's worst case: every contact, stop and foot switching, samples */
    if (c.nev + 4 * (D.nc + D.nu + D.nf) + 8 > c.maxev || (nrec && c.nsmp + 64 > c.maxsmp)) {
      reason = CT_FULL;
      break;
    }
    ct_store(s, st);  /* the rollback point */
    const int nev0 = c.nev, nsmp0 = c.nsmp;
    const long cuts0 = c.cuts;
    int guard = mid ? 1 : 0, failed = 0;
    c.heel = 0;
    while (target - s->t > 1e-12 * (fabs(target) > 1.0 ? fabs(target) : 1.0)) {
      guard += 1;
      if (guard > 10000) { failed = 1; break; }
      double h = guard == 1 ? dt : target - s->t;
      if (ct_solve_cut(&c, s, h, s1, guard == 1, &h)) { failed = 1; break; }
      if (ct_handle(&c, s, s1, h, nx, 0)) { failed = 1; break; }
      CState *tmp = s; s = nx; nx = tmp;
      ct_sample(&c, s);
      if (c.overflow) { failed = 1; break; }
      if (c.heel && target - s->t > 1e-12 * (fabs(target) > 1.0 ? fabs(target) : 1.0)) break;
      c.heel = 0;
    }
    if (failed) {
      ct_load(st, s);
      c.nev = nev0; c.nsmp = nsmp0; c.cuts = cuts0;
      reason = CT_FALLBACK;
      break;
    }
    if (c.heel) {  /* mid sub-step: the caller takes the heel strike's state, then resumes */
      ct_store(s, st);
      st[1] = start_steps;
      st[2] = target;
      info[0] = done; info[1] = c.iters; info[2] = c.solves; info[3] = CT_HEEL; info[4] = c.worst;
      info[5] = c.nev; info[6] = c.nsmp; info[7] = c.cuts;
      return CT_HEEL;
    }
    s->steps = start_steps + 1;
    mid = 0;
    done++;
  }
  ct_store(s, st);
  st[2] = mid ? sub_target : NAN;
  info[0] = done; info[1] = c.iters; info[2] = c.solves; info[3] = reason; info[4] = c.worst;
  info[5] = c.nev; info[6] = c.nsmp; info[7] = c.cuts;
  return reason;
}

/* Many simulators' control steps in one call, on up to nthreads threads (the caller's
 * among them), for a batched vector env: one call, made without the GIL, runs every
 * env's control_run, so that the compiled work of different envs overlaps.
 *
 * jobs: njobs rows of CT_JOBW 64-bit words, control_run's arguments as integers
 *   [n_steps, desc, settings, st, ev, maxev, rec, nrec, smp, maxsmp, info, work,
 *    terrain, reason out]
 * (terrain: that simulator's terrain buffer, or 0 for level ground). Jobs share
 * nothing: each has its own buffers and workspace, and the thread that takes a job
 * binds the job's terrain for it. Rows are taken in order from a shared counter, so
 * which thread runs which job varies, but no job's arithmetic depends on it. The
 * caller's own terrain binding is restored before the call returns.
 *
 * The helper threads are started once, at the first call that asks for them, and then
 * wait on a condition variable between calls: a thread started afresh for every call
 * would set up its thread-local state (control_run's buffers) each time. One batched
 * call runs at a time in a process (a mutex); a child process after fork() starts its
 * own helpers when it needs them.
 * Returns the number of threads that ran (1 when no helper could start). */
#include <pthread.h>
#include <stdint.h>
#define CT_JOBW 14
#define CT_MAXTHREADS 64

typedef struct { long long *jobs; int njobs; int next; } CtBatch;

static void *ct_batch_worker(void *arg) {
  CtBatch *b = (CtBatch *)arg;
  for (;;) {
    const int k = __atomic_fetch_add(&b->next, 1, __ATOMIC_RELAXED);
    if (k >= b->njobs) break;
    long long *j = b->jobs + (long)k * CT_JOBW;
    terrain_bind((const double *)(intptr_t)j[12]);
    j[13] = control_run((int)j[0], (const double *)(intptr_t)j[1], (const double *)(intptr_t)j[2],
                        (double *)(intptr_t)j[3], (double *)(intptr_t)j[4], (int)j[5], (const int *)(intptr_t)j[6],
                        (int)j[7], (double *)(intptr_t)j[8], (int)j[9], (double *)(intptr_t)j[10],
                        (double *)(intptr_t)j[11]);
  }
  return 0;
}

static struct {
  pthread_mutex_t call;            /* one batched call at a time */
  pthread_mutex_t mu;              /* guards the fields below */
  pthread_cond_t go, done;
  int helpers, active, running, forked_hook;
  long gen, spawn_gen;          /* spawn_gen: gen before the call that started a helper */
  CtBatch *b;
} CT_POOL = {PTHREAD_MUTEX_INITIALIZER, PTHREAD_MUTEX_INITIALIZER, PTHREAD_COND_INITIALIZER,
             PTHREAD_COND_INITIALIZER, 0, 0, 0, 0, 0, 0, 0};

static void *ct_pool_thread(void *arg) {
  const int me = (int)(intptr_t)arg;
  pthread_mutex_lock(&CT_POOL.mu);
  long seen = CT_POOL.spawn_gen;  /* the call that started this helper counts on it */
  for (;;) {
    while (CT_POOL.gen == seen) pthread_cond_wait(&CT_POOL.go, &CT_POOL.mu);
    seen = CT_POOL.gen;
    if (me < CT_POOL.active) {
      CtBatch *b = CT_POOL.b;
      pthread_mutex_unlock(&CT_POOL.mu);
      ct_batch_worker(b);
      pthread_mutex_lock(&CT_POOL.mu);
      if (--CT_POOL.running == 0) pthread_cond_signal(&CT_POOL.done);
    }
  }
  return 0;
}

static void ct_pool_after_fork(void) {  /* the child has none of the parent's helpers */
  pthread_mutex_init(&CT_POOL.call, 0);
  pthread_mutex_init(&CT_POOL.mu, 0);
  pthread_cond_init(&CT_POOL.go, 0);
  pthread_cond_init(&CT_POOL.done, 0);
  CT_POOL.helpers = CT_POOL.active = CT_POOL.running = 0;
}

int control_run_batch(int njobs, long long *jobs, int nthreads) {
  CtBatch b;
  b.jobs = jobs; b.njobs = njobs; b.next = 0;
  if (nthreads > njobs) nthreads = njobs;
  if (nthreads > CT_MAXTHREADS) nthreads = CT_MAXTHREADS;
  const double *mine = TERRAIN;
  pthread_mutex_lock(&CT_POOL.call);
  pthread_mutex_lock(&CT_POOL.mu);
  if (!CT_POOL.forked_hook) {
    pthread_atfork(0, 0, ct_pool_after_fork);
    CT_POOL.forked_hook = 1;
  }
  CT_POOL.spawn_gen = CT_POOL.gen;
  while (CT_POOL.helpers < nthreads - 1) {
    pthread_t th;
    if (pthread_create(&th, 0, ct_pool_thread, (void *)(intptr_t)CT_POOL.helpers) != 0) break;
    pthread_detach(th);
    CT_POOL.helpers++;
  }
  const int helpers = nthreads - 1 < CT_POOL.helpers ? nthreads - 1 : CT_POOL.helpers;
  if (helpers > 0) {
    CT_POOL.b = &b;
    CT_POOL.active = helpers;
    CT_POOL.running = helpers;
    CT_POOL.gen++;
    pthread_cond_broadcast(&CT_POOL.go);
  }
  pthread_mutex_unlock(&CT_POOL.mu);
  ct_batch_worker(&b);
  if (helpers > 0) {
    pthread_mutex_lock(&CT_POOL.mu);
    while (CT_POOL.running > 0) pthread_cond_wait(&CT_POOL.done, &CT_POOL.mu);
    pthread_mutex_unlock(&CT_POOL.mu);
  }
  pthread_mutex_unlock(&CT_POOL.call);
  TERRAIN = mine;
  return helpers + 1;
}

/* control_run_batch's row width and thread cap, for its caller to check its own against */
void control_batch_layout(int *out) { out[0] = CT_JOBW; out[1] = CT_MAXTHREADS; }
