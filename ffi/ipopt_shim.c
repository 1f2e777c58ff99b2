/* ipopt_shim.c: thin C shim over Ipopt's C interface: create, set options, solve, free. */
#include "ipopt_shim.h"

#include <stdio.h>
#include <unistd.h>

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
    case PLAN_OPTION_INT: return AddIpoptIntOption(problem, name, option->int_value);
    case PLAN_OPTION_NUM: return AddIpoptNumOption(problem, name, option->num_value);
    default: return FALSE;
    }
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
    /* Never let ./ipopt.opt override what plan set, and never print the banner. */
    const plan_option fixed[2] = {
        {"option_file_name", PLAN_OPTION_STR, "", 0, 0.0},
        {"sb", PLAN_OPTION_STR, "yes", 0, 0.0},
    };
    for (int i = 0; i < 2; ++i) {
        if (!set_option(problem, &fixed[i])) {
            FreeIpoptProblem(problem);
            *rejected_option = -1 - i;
            return PLAN_SHIM_OPTION_REJECTED;
        }
    }
    for (int i = 0; i < n_options; ++i) {
        if (!set_option(problem, &options[i])) {
            FreeIpoptProblem(problem);
            *rejected_option = i;
            return PLAN_SHIM_OPTION_REJECTED;
        }
    }
    if (!SetIntermediateCallback(problem, record_iteration)) {
        FreeIpoptProblem(problem);
        return PLAN_SHIM_CREATE_FAILED;
    }

    /* Ipopt's journal (and any Fortran output of MUMPS) goes to file descriptor 1; point it at
     * standard error for the duration of the solve, then restore it. Best effort: with a closed
     * descriptor the output is simply dropped, which never changes the result. */
    fflush(stdout);
    int saved_stdout = dup(STDOUT_FILENO);
    int redirected = dup2(STDERR_FILENO, STDOUT_FILENO) >= 0;
    context->iterations = 0;
    *status = IpoptSolve(problem, x, NULL, objective, NULL, NULL, NULL, context);
    fflush(stdout);
    int restored = 1;
    if (saved_stdout >= 0) {
        restored = dup2(saved_stdout, STDOUT_FILENO) >= 0;
        close(saved_stdout);
    } else if (redirected) {
        close(STDOUT_FILENO);
    }
    FreeIpoptProblem(problem);
    return restored ? PLAN_SHIM_SOLVED : PLAN_SHIM_RESTORE_FAILED;
}
