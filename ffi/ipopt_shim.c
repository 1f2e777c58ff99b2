/* ipopt_shim.c: thin C shim over Ipopt's C interface: create, set options, solve, free. */
#include "ipopt_shim.h"

#include <fcntl.h>
#include <stddef.h>
#include <stdio.h>
#include <unistd.h>

/* The Rust mirror (src/solver/ipopt.rs, mod sys) declares Ipopt's Index and Bool as c_int and Number as
 * f64. An Ipopt built with other types would be called with the wrong ABI: refuse to compile. */
_Static_assert(sizeof(Index) == sizeof(int), "Ipopt's Index is not a C int; src/solver/ipopt.rs assumes it is");
_Static_assert(sizeof(Bool) == sizeof(int), "Ipopt's Bool is not a C int; src/solver/ipopt.rs assumes it is");
_Static_assert(sizeof(Number) == sizeof(double), "Ipopt's Number is not a double; src/solver/ipopt.rs assumes it is");

void plan_abi_layout(size_t out[PLAN_ABI_LAYOUT_LEN]) {
    out[0] = sizeof(plan_context);
    out[1] = offsetof(plan_context, iterations);
    out[2] = sizeof(plan_option);
    out[3] = offsetof(plan_option, num_value);
    out[4] = sizeof(plan_nlp);
    out[5] = offsetof(plan_nlp, eval_f);
    out[6] = offsetof(plan_nlp, eval_h);
}

static Bool record_iteration(Index alg_mod, Index iter_count, Number obj_value, Number inf_pr,
                             Number inf_du, Number mu, Number d_norm, Number regularization_size,
                             Number alpha_du, Number alpha_pr, Index ls_trials,
                             UserDataPtr user_data) {
    (void)alg_mod; (void)obj_value; (void)inf_pr; (void)inf_du; (void)mu; (void)d_norm;
    (void)regularization_size; (void)alpha_du; (void)alpha_pr; (void)ls_trials;
    plan_context *context = (plan_context *)user_data;
    context->iterations = iter_count;
    if (context->keep_going != NULL && !context->keep_going(context->user, iter_count)) {
        return FALSE;
    }
    return TRUE;
}

static int set_option(IpoptProblem problem, const plan_option *option) {
    /* Ipopt's setters take non-const char*, but do not modify the strings. */
    char *name = (char *)option->name;
    switch (option->kind) {
    case PLAN_OPTION_STR: return AddIpoptStrOption(problem, name, (char *)option->str_value);
    case PLAN_OPTION_INT:
        /* A TOML integer may be meant for a Number option (mu_init = 1): try both. */
        return AddIpoptIntOption(problem, name, option->int_value) ||
               AddIpoptNumOption(problem, name, (Number)option->int_value);
    case PLAN_OPTION_NUM: return AddIpoptNumOption(problem, name, option->num_value);
    default: return FALSE;
    }
}

/* Points file descriptor 1 at `target` and returns a duplicate of the old one (or -1). */
static int redirect_stdout(int target, int *redirected) {
    fflush(stdout);
    int saved = dup(STDOUT_FILENO);
    *redirected = target >= 0 && dup2(target, STDOUT_FILENO) >= 0;
    return saved;
}

/* Undoes redirect_stdout; returns 0 when standard output could not be put back. */
static int restore_stdout(int saved, int redirected) {
    fflush(stdout);
    int ok = 1;
    if (saved >= 0) {
        ok = !redirected || dup2(saved, STDOUT_FILENO) >= 0;
        close(saved);
    } else if (redirected) {
        close(STDOUT_FILENO);
    }
    return ok;
}

static int set_options(IpoptProblem problem, const plan_option *options, int n_options,
                       int *rejected_option) {
    /* Never let ./ipopt.opt override what plan set, and never print the banner. */
    const plan_option fixed[2] = {
        {"option_file_name", PLAN_OPTION_STR, "", 0, 0.0},
        {"sb", PLAN_OPTION_STR, "yes", 0, 0.0},
    };
    for (int i = 0; i < 2; ++i) {
        if (!set_option(problem, &fixed[i])) {
            *rejected_option = -1 - i;
            return 0;
        }
    }
    for (int i = 0; i < n_options; ++i) {
        if (!set_option(problem, &options[i])) {
            *rejected_option = i;
            return 0;
        }
    }
    return 1;
}

int plan_solve(const plan_nlp *nlp, const plan_option *options, int n_options,
               double *x, double *objective, plan_context *context,
               int *status, int *rejected_option) {
    IpoptProblem problem = CreateIpoptProblem(
        nlp->n, (Number *)nlp->x_lower, (Number *)nlp->x_upper, nlp->m, (Number *)nlp->g_lower,
        (Number *)nlp->g_upper, nlp->nnz_jac, nlp->nnz_hess, 0, nlp->eval_f, nlp->eval_g,
        nlp->eval_grad_f, nlp->eval_jac_g, nlp->eval_h);
    if (problem == NULL) {
        return PLAN_SHIM_CREATE_FAILED;
    }

    /* Ipopt reports a rejected option on standard output; plan reports it itself, so Ipopt's
     * message goes to /dev/null. */
    int null_fd = open("/dev/null", O_WRONLY);
    int redirected;
    int saved = redirect_stdout(null_fd, &redirected);
    int options_ok = set_options(problem, options, n_options, rejected_option);
    int restored = restore_stdout(saved, redirected);
    if (null_fd >= 0) close(null_fd);
    if (!options_ok || !restored) {
        FreeIpoptProblem(problem);
        return !restored ? PLAN_SHIM_RESTORE_FAILED : PLAN_SHIM_OPTION_REJECTED;
    }
    if (!SetIntermediateCallback(problem, record_iteration)) {
        FreeIpoptProblem(problem);
        return PLAN_SHIM_CREATE_FAILED;
    }

    /* Ipopt's journal (and any Fortran output of MUMPS) goes to file descriptor 1: point it at
     * standard error for the solve, so it can never mix with a CSV on standard output. Best
     * effort: with a closed descriptor the output is dropped, which never changes the result. */
    saved = redirect_stdout(STDERR_FILENO, &redirected);
    context->iterations = 0;
    *status = IpoptSolve(problem, x, NULL, objective, NULL, NULL, NULL, context);
    restored = restore_stdout(saved, redirected);
    FreeIpoptProblem(problem);
    return restored ? PLAN_SHIM_SOLVED : PLAN_SHIM_RESTORE_FAILED;
}
