/* baseline.c: bare-C benchmark baseline that hands the seed trajectory NLP straight to Ipopt's C interface with exact derivatives. */
/*
 * Seed formulation: 2D double integrator, multiple shooting, interleaved
 * variables [x_0,u_0,x_1,u_1,...,x_{N-1},u_{N-1},x_N], x=(px,py,vx,vy),
 * u=(ax,ay).  Constraints: x_0 = start, x_{k+1} - A x_k - B u_k = 0.
 * Cost: w_u sum|u_k|^2 + w_s sum|u_{k+1}-u_k|^2 + w_t |x_N-x_goal|^2
 *       + w_o sum_{k=1..N} sum_obst P(px_k,py_k),
 * P = sp(px-xmin) sp(xmax-px) sp(py-ymin) sp(ymax-py), sp(z)=ln(1+e^{a z})/a.
 * --scale per-second (plan's weights.scale): the sums as integrals over time, i.e. the weights
 * on the grid are w_u dt, w_s/dt (|du/dt|^2 dt per step), w_t, w_o dt.
 *
 * Build: cc -O2 -I/usr/include/coin bench/baseline.c -o target/bench/baseline -lipopt -lm
 * Usage: baseline [--steps N] [--dt DT] [--weights WU,WS,WT,WO] [--scale per-step|per-second]
 *                 [--repeat R] [--csv FILE] [--opt name=value]...
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "IpStdCInterface.h"

#define NX 4
#define NU 2
#define NS (NX + NU) /* variables per stage */

typedef struct {
    double xmin, ymin, xmax, ymax;
} Box;

typedef struct {
    int N;
    double dt;
    double start[NX], goal[NX];
    double amax[NU];
    double wu, ws, wt, wo;
    double alpha;
    double guess[NU];
    int nobs;
    const Box *obs;
    int last_iter; /* written by the intermediate callback */
} Problem;

static const Box SEED_OBS[1] = {{3.5, 2.5, 6.2, 5.5}};

/* ---- softplus and its derivatives, overflow-free ---- */
static double softplus(double a, double z)
{
    double t = a * z;
    return (fmax(t, 0.0) + log1p(exp(-fabs(t)))) / a;
}
static double logistic(double t)
{
    if (t >= 0) return 1.0 / (1.0 + exp(-t));
    double e = exp(t);
    return e / (1.0 + e);
}
/* s = sp(z), d = sp'(z) = l(a z), dd = sp''(z) = a l (1-l) */
static void softplus3(double a, double z, double *s, double *d, double *dd)
{
    double l = logistic(a * z);
    *s = softplus(a, z);
    *d = l;
    *dd = a * l * (1.0 - l);
}

/* Penalty of one box at (px,py) with gradient and lower-triangle Hessian
 * (hxx, hyx, hyy).  P = X(px) Y(py), X = s1 s2, Y = s3 s4. */
static double box_penalty(double a, const Box *b, double px, double py,
                          double *gx, double *gy, double *hxx, double *hyx, double *hyy)
{
    double s1, d1, e1, s2, d2, e2, s3, d3, e3, s4, d4, e4;
    softplus3(a, px - b->xmin, &s1, &d1, &e1);
    softplus3(a, b->xmax - px, &s2, &d2, &e2);
    softplus3(a, py - b->ymin, &s3, &d3, &e3);
    softplus3(a, b->ymax - py, &s4, &d4, &e4);
    double X = s1 * s2, Y = s3 * s4;
    double Xp = d1 * s2 - s1 * d2;                  /* inner derivative of (xmax-px) is -1 */
    double Xpp = e1 * s2 - 2.0 * d1 * d2 + s1 * e2;
    double Yp = d3 * s4 - s3 * d4;
    double Ypp = e3 * s4 - 2.0 * d3 * d4 + s3 * e4;
    if (gx) {
        *gx = Xp * Y;
        *gy = X * Yp;
    }
    if (hxx) {
        *hxx = Xpp * Y;
        *hyx = Xp * Yp;
        *hyy = X * Ypp;
    }
    return X * Y;
}

static inline int ix(int k) { return NS * k; }          /* x_k offset */
static inline int iu(int k) { return NS * k + NX; }     /* u_k offset */

/* ---- Ipopt callbacks ---- */
static Bool eval_f(Index n, Number *x, Bool new_x, Number *obj, UserDataPtr ud)
{
    (void)n; (void)new_x;
    const Problem *p = ud;
    int N = p->N;
    double J = 0.0, Ju = 0.0, Js = 0.0, Jt = 0.0, Jo = 0.0;
    for (int k = 0; k < N; k++) {
        const double *u = x + iu(k);
        Ju += u[0] * u[0] + u[1] * u[1];
        if (k + 1 < N) {
            const double *v = x + iu(k + 1);
            double a = v[0] - u[0], b = v[1] - u[1];
            Js += a * a + b * b;
        }
    }
    const double *xN = x + ix(N);
    for (int i = 0; i < NX; i++) {
        double e = xN[i] - p->goal[i];
        Jt += e * e;
    }
    for (int k = 1; k <= N; k++) {
        const double *xk = x + ix(k);
        for (int o = 0; o < p->nobs; o++)
            Jo += box_penalty(p->alpha, &p->obs[o], xk[0], xk[1], NULL, NULL, NULL, NULL, NULL);
    }
    J = p->wu * Ju + p->ws * Js + p->wt * Jt + p->wo * Jo;
    *obj = J;
    return TRUE;
}

static Bool eval_grad_f(Index n, Number *x, Bool new_x, Number *g, UserDataPtr ud)
{
    (void)new_x;
    const Problem *p = ud;
    int N = p->N;
    memset(g, 0, sizeof(double) * (size_t)n);
    for (int k = 0; k < N; k++) {
        const double *u = x + iu(k);
        double *gu = g + iu(k);
        for (int c = 0; c < NU; c++) {
            gu[c] += 2.0 * p->wu * u[c];
            if (k + 1 < N) {
                double d = x[iu(k + 1) + c] - u[c];
                gu[c] -= 2.0 * p->ws * d;
                g[iu(k + 1) + c] += 2.0 * p->ws * d;
            }
        }
    }
    for (int i = 0; i < NX; i++)
        g[ix(N) + i] += 2.0 * p->wt * (x[ix(N) + i] - p->goal[i]);
    for (int k = 1; k <= N; k++) {
        const double *xk = x + ix(k);
        for (int o = 0; o < p->nobs; o++) {
            double gx, gy;
            box_penalty(p->alpha, &p->obs[o], xk[0], xk[1], &gx, &gy, NULL, NULL, NULL);
            g[ix(k)] += p->wo * gx;
            g[ix(k) + 1] += p->wo * gy;
        }
    }
    return TRUE;
}

static Bool eval_g(Index n, Number *x, Bool new_x, Index m, Number *gv, UserDataPtr ud)
{
    (void)n; (void)new_x; (void)m;
    const Problem *p = ud;
    int N = p->N;
    double dt = p->dt, h = 0.5 * dt * dt;
    for (int i = 0; i < NX; i++) gv[i] = x[i];
    for (int k = 0; k < N; k++) {
        const double *xk = x + ix(k), *u = x + iu(k), *xn = x + ix(k + 1);
        double *r = gv + NX * (k + 1);
        r[0] = xn[0] - (xk[0] + dt * xk[2] + h * u[0]);
        r[1] = xn[1] - (xk[1] + dt * xk[3] + h * u[1]);
        r[2] = xn[2] - (xk[2] + dt * u[0]);
        r[3] = xn[3] - (xk[3] + dt * u[1]);
    }
    return TRUE;
}

static Bool eval_jac_g(Index n, Number *x, Bool new_x, Index m, Index nele,
                       Index *iRow, Index *jCol, Number *val, UserDataPtr ud)
{
    (void)n; (void)x; (void)new_x; (void)m;
    const Problem *p = ud;
    int N = p->N;
    double dt = p->dt, h = 0.5 * dt * dt;
    int e = 0;
    if (val == NULL) {
        for (int i = 0; i < NX; i++) { iRow[e] = i; jCol[e] = i; e++; }
        for (int k = 0; k < N; k++) {
            int r = NX * (k + 1), xk = ix(k), u = iu(k), xn = ix(k + 1);
            /* row px */
            iRow[e] = r; jCol[e] = xk + 0; e++;
            iRow[e] = r; jCol[e] = xk + 2; e++;
            iRow[e] = r; jCol[e] = u + 0; e++;
            iRow[e] = r; jCol[e] = xn + 0; e++;
            /* row py */
            iRow[e] = r + 1; jCol[e] = xk + 1; e++;
            iRow[e] = r + 1; jCol[e] = xk + 3; e++;
            iRow[e] = r + 1; jCol[e] = u + 1; e++;
            iRow[e] = r + 1; jCol[e] = xn + 1; e++;
            /* row vx */
            iRow[e] = r + 2; jCol[e] = xk + 2; e++;
            iRow[e] = r + 2; jCol[e] = u + 0; e++;
            iRow[e] = r + 2; jCol[e] = xn + 2; e++;
            /* row vy */
            iRow[e] = r + 3; jCol[e] = xk + 3; e++;
            iRow[e] = r + 3; jCol[e] = u + 1; e++;
            iRow[e] = r + 3; jCol[e] = xn + 3; e++;
        }
    } else {
        for (int i = 0; i < NX; i++) val[e++] = 1.0;
        for (int k = 0; k < N; k++) {
            val[e++] = -1.0; val[e++] = -dt; val[e++] = -h; val[e++] = 1.0;
            val[e++] = -1.0; val[e++] = -dt; val[e++] = -h; val[e++] = 1.0;
            val[e++] = -1.0; val[e++] = -dt; val[e++] = 1.0;
            val[e++] = -1.0; val[e++] = -dt; val[e++] = 1.0;
        }
    }
    if (e != nele) {
        fprintf(stderr, "baseline: internal error: jacobian nnz %d != %d\n", e, (int)nele);
        return FALSE;
    }
    return TRUE;
}

/* Lower-triangle Hessian of the Lagrangian; constraints are linear, so only
 * obj_factor * Hess(J).  Structure (7N entries):
 *   per u_k (k<N): (ax,ax), (ay,ay)  and for k>=1: (ax_k, ax_{k-1}), (ay_k, ay_{k-1})
 *   per x_k (k>=1): (px,px), (py,px), (py,py);  x_N adds (vx,vx), (vy,vy). */
static int hess_nnz(int N) { return 7 * N; }

static Bool eval_h(Index n, Number *x, Bool new_x, Number sigma, Index m,
                   Number *lambda, Bool new_lambda, Index nele, Index *iRow,
                   Index *jCol, Number *val, UserDataPtr ud)
{
    (void)n; (void)new_x; (void)m; (void)lambda; (void)new_lambda;
    const Problem *p = ud;
    int N = p->N;
    int e = 0;
    if (val == NULL) {
        for (int k = 0; k < N; k++) {
            int u = iu(k);
            iRow[e] = u; jCol[e] = u; e++;
            iRow[e] = u + 1; jCol[e] = u + 1; e++;
            if (k >= 1) {
                int up = iu(k - 1);
                iRow[e] = u; jCol[e] = up; e++;
                iRow[e] = u + 1; jCol[e] = up + 1; e++;
            }
        }
        for (int k = 1; k <= N; k++) {
            int xk = ix(k);
            iRow[e] = xk; jCol[e] = xk; e++;
            iRow[e] = xk + 1; jCol[e] = xk; e++;
            iRow[e] = xk + 1; jCol[e] = xk + 1; e++;
        }
        iRow[e] = ix(N) + 2; jCol[e] = ix(N) + 2; e++;
        iRow[e] = ix(N) + 3; jCol[e] = ix(N) + 3; e++;
    } else {
        for (int k = 0; k < N; k++) {
            int nd = (k > 0) + (k + 1 < N); /* smoothness differences touching u_k */
            double d = sigma * (2.0 * p->wu + 2.0 * p->ws * nd);
            val[e++] = d;
            val[e++] = d;
            if (k >= 1) {
                val[e++] = -sigma * 2.0 * p->ws;
                val[e++] = -sigma * 2.0 * p->ws;
            }
        }
        for (int k = 1; k <= N; k++) {
            const double *xk = x + ix(k);
            double hxx = 0, hyx = 0, hyy = 0;
            for (int o = 0; o < p->nobs; o++) {
                double a, b, c;
                box_penalty(p->alpha, &p->obs[o], xk[0], xk[1], NULL, NULL, &a, &b, &c);
                hxx += a; hyx += b; hyy += c;
            }
            double t = (k == N) ? 2.0 * p->wt : 0.0;
            val[e++] = sigma * (p->wo * hxx + t);
            val[e++] = sigma * (p->wo * hyx);
            val[e++] = sigma * (p->wo * hyy + t);
        }
        val[e++] = sigma * 2.0 * p->wt;
        val[e++] = sigma * 2.0 * p->wt;
    }
    if (e != nele) {
        fprintf(stderr, "baseline: internal error: hessian nnz %d != %d\n", e, (int)nele);
        return FALSE;
    }
    return TRUE;
}

static Bool intermediate(Index alg_mod, Index iter_count, Number obj_value,
                         Number inf_pr, Number inf_du, Number mu, Number d_norm,
                         Number reg, Number alpha_du, Number alpha_pr,
                         Index ls_trials, UserDataPtr ud)
{
    (void)alg_mod; (void)obj_value; (void)inf_pr; (void)inf_du; (void)mu;
    (void)d_norm; (void)reg; (void)alpha_du; (void)alpha_pr; (void)ls_trials;
    ((Problem *)ud)->last_iter = iter_count;
    return TRUE;
}

/* ---- option handling ---- */
typedef struct {
    char *name, *value;
} Opt;

static int parse_long(const char *s, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end) return 0;
    *out = v;
    return 1;
}
static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end) return 0;
    *out = v;
    return 1;
}

/* Ipopt prints a type-mismatch message on stdout when e.g. an integer is
 * offered for a Number option; silence stdout around the trial setters and
 * only complain (loudly, on stderr) if no type is accepted. */
static int quiet_begin(void)
{
    fflush(stdout);
    int saved = dup(STDOUT_FILENO);
    int nul = open("/dev/null", O_WRONLY);
    if (saved >= 0 && nul >= 0) dup2(nul, STDOUT_FILENO);
    if (nul >= 0) close(nul);
    return saved;
}
static void quiet_end(int saved)
{
    fflush(stdout);
    if (saved >= 0) {
        dup2(saved, STDOUT_FILENO);
        close(saved);
    }
}

static void set_user_opt(IpoptProblem nlp, const Opt *o)
{
    long iv;
    double dv;
    int ok = 0;
    int saved = quiet_begin();
    if (parse_long(o->value, &iv) && AddIpoptIntOption(nlp, o->name, (Int)iv)) ok = 1;
    else if (parse_double(o->value, &dv) && AddIpoptNumOption(nlp, o->name, dv)) ok = 1;
    else if (AddIpoptStrOption(nlp, o->name, o->value)) ok = 1;
    quiet_end(saved);
    if (!ok) {
        /* repeat the attempt that matches the value's syntax, unsilenced, so
         * Ipopt's own diagnostic is visible */
        if (parse_long(o->value, &iv)) AddIpoptIntOption(nlp, o->name, (Int)iv);
        else if (parse_double(o->value, &dv)) AddIpoptNumOption(nlp, o->name, dv);
        else AddIpoptStrOption(nlp, o->name, o->value);
        fflush(stdout);
        fprintf(stderr, "baseline: Ipopt rejected option %s=%s (tried int, num, string)\n",
                o->name, o->value);
        exit(2);
    }
}

static void set_fixed(IpoptProblem nlp)
{
    int ok = 1;
    ok &= AddIpoptStrOption(nlp, "sb", "yes");
    ok &= AddIpoptStrOption(nlp, "option_file_name", "");
    ok &= AddIpoptNumOption(nlp, "tol", 1e-8);
    ok &= AddIpoptIntOption(nlp, "max_iter", 1000);
    ok &= AddIpoptIntOption(nlp, "print_level", 0);
    if (!ok) {
        fprintf(stderr, "baseline: Ipopt rejected one of the fixed options\n");
        exit(2);
    }
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void usage(FILE *f)
{
    fprintf(f, "usage: baseline [--steps N] [--dt DT] [--weights WU,WS,WT,WO] [--scale per-step|per-second]\n"
               "                [--repeat R] [--csv FILE] [--opt name=value]...\n");
}

int main(int argc, char **argv)
{
    Problem p = {
        .N = 20, .dt = 0.25,
        .start = {0, 0, 0, 0}, .goal = {10, 8, 0, 0},
        .amax = {3, 3},
        .wu = 0.1, .ws = 0.5, .wt = 600, .wo = 500,
        .alpha = 10, .guess = {1.5, 1.5},
        .nobs = 1, .obs = SEED_OBS,
    };
    int repeat = 1;
    int per_second = 0;
    const char *csv = NULL;
    Opt *opts = calloc((size_t)argc, sizeof(Opt));
    int nopts = 0;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        long lv;
        double dv;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) { usage(stdout); return 0; }
        if (!v) { fprintf(stderr, "baseline: %s needs a value\n", a); usage(stderr); return 2; }
        if (!strcmp(a, "--steps")) {
            if (!parse_long(v, &lv) || lv < 1 || lv > 50000000) { fprintf(stderr, "baseline: bad --steps %s\n", v); return 2; }
            p.N = (int)lv;
        } else if (!strcmp(a, "--dt")) {
            if (!parse_double(v, &dv) || !(dv > 0) || !isfinite(dv)) { fprintf(stderr, "baseline: bad --dt %s\n", v); return 2; }
            p.dt = dv;
        } else if (!strcmp(a, "--weights")) {
            char tail;
            if (sscanf(v, "%lf,%lf,%lf,%lf%c", &p.wu, &p.ws, &p.wt, &p.wo, &tail) != 4
                || !(p.wu >= 0 && p.ws >= 0 && p.wt >= 0 && p.wo >= 0)
                || !isfinite(p.wu + p.ws + p.wt + p.wo)) {
                fprintf(stderr, "baseline: bad --weights %s (want WU,WS,WT,WO, each >= 0)\n", v);
                return 2;
            }
        } else if (!strcmp(a, "--scale")) {
            if (!strcmp(v, "per-second")) per_second = 1;
            else if (!strcmp(v, "per-step")) per_second = 0;
            else { fprintf(stderr, "baseline: bad --scale %s (per-step or per-second)\n", v); return 2; }
        } else if (!strcmp(a, "--repeat")) {
            if (!parse_long(v, &lv) || lv < 1) { fprintf(stderr, "baseline: bad --repeat %s\n", v); return 2; }
            repeat = (int)lv;
        } else if (!strcmp(a, "--csv")) {
            csv = v;
        } else if (!strcmp(a, "--opt")) {
            const char *eq = strchr(v, '=');
            if (!eq || eq == v) { fprintf(stderr, "baseline: --opt wants name=value, got %s\n", v); return 2; }
            opts[nopts].name = strndup(v, (size_t)(eq - v));
            opts[nopts].value = strdup(eq + 1);
            nopts++;
        } else {
            fprintf(stderr, "baseline: unknown argument %s\n", a);
            usage(stderr);
            return 2;
        }
        i++;
    }

    if (per_second) {
        p.wu *= p.dt;
        p.ws /= p.dt;
        p.wo *= p.dt;
    }
    int N = p.N;
    Index n = NS * N + NX, m = NX * (N + 1);
    Index nj = NX + 14 * N, nh = hess_nnz(N);
    double *xl = malloc(sizeof(double) * (size_t)n), *xu = malloc(sizeof(double) * (size_t)n);
    double *gl = calloc((size_t)m, sizeof(double)), *gu = calloc((size_t)m, sizeof(double));
    double *x = malloc(sizeof(double) * (size_t)n);
    double *times = malloc(sizeof(double) * (size_t)repeat);
    for (Index i = 0; i < n; i++) { xl[i] = -2e19; xu[i] = 2e19; }
    for (int k = 0; k < N; k++)
        for (int c = 0; c < NU; c++) { xl[iu(k) + c] = -p.amax[c]; xu[iu(k) + c] = p.amax[c]; }
    for (int i = 0; i < NX; i++) gl[i] = gu[i] = p.start[i];

    enum ApplicationReturnStatus status = 0;
    double cost = NAN;
    for (int r = 0; r < repeat; r++) {
        IpoptProblem nlp = CreateIpoptProblem(n, xl, xu, m, gl, gu, nj, nh, 0,
                                              eval_f, eval_g, eval_grad_f, eval_jac_g, eval_h);
        if (!nlp) { fprintf(stderr, "baseline: CreateIpoptProblem failed\n"); return 1; }
        set_fixed(nlp);
        for (int i = 0; i < nopts; i++) set_user_opt(nlp, &opts[i]);
        SetIntermediateCallback(nlp, intermediate);
        /* initial guess: X = 0, U = +g for k < N/2, -g afterwards */
        memset(x, 0, sizeof(double) * (size_t)n);
        for (int k = 0; k < N; k++)
            for (int c = 0; c < NU; c++) x[iu(k) + c] = (k < N / 2) ? p.guess[c] : -p.guess[c];
        p.last_iter = -1;
        double t0 = now_s();
        status = IpoptSolve(nlp, x, NULL, &cost, NULL, NULL, NULL, &p);
        times[r] = now_s() - t0;
        FreeIpoptProblem(nlp);
    }
    qsort(times, (size_t)repeat, sizeof(double), cmp_double);
    double med = (repeat % 2) ? times[repeat / 2] : 0.5 * (times[repeat / 2 - 1] + times[repeat / 2]);
    const double *xN = x + ix(N);
    double terr = hypot(xN[0] - p.goal[0], xN[1] - p.goal[1]);
    printf("status=%d iterations=%d cost=%.15g terminal_position_error=%.6g solve_s=%.6f repeat=%d min_s=%.6f N=%d dt=%g\n",
           (int)status, p.last_iter, cost, terr, med, repeat, times[0], N, p.dt);

    if (csv) {
        FILE *f = fopen(csv, "w");
        if (!f) { fprintf(stderr, "baseline: cannot write %s: %s\n", csv, strerror(errno)); return 1; }
        fprintf(f, "k,t,px,py,vx,vy,ax,ay\n");
        for (int k = 0; k <= N; k++) {
            const double *xk = x + ix(k);
            fprintf(f, "%d,%.17g,%.17g,%.17g,%.17g,%.17g", k, k * p.dt, xk[0], xk[1], xk[2], xk[3]);
            if (k < N) fprintf(f, ",%.17g,%.17g\n", x[iu(k)], x[iu(k) + 1]);
            else fprintf(f, ",,\n");
        }
        if (fclose(f)) { fprintf(stderr, "baseline: error writing %s\n", csv); return 1; }
    }
    return (status == Solve_Succeeded || status == Solved_To_Acceptable_Level) ? 0 : 1;
}
