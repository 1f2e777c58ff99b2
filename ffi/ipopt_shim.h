/* ipopt_shim.h: the C boundary between plan's Rust code and Ipopt's C interface (IpStdCInterface.h). */
#ifndef PLAN_IPOPT_SHIM_H
#define PLAN_IPOPT_SHIM_H

#include <stddef.h>

#include "IpStdCInterface.h"

/* Handed to Ipopt as user_data: every callback receives it. The Rust side owns `user`. */
typedef struct plan_context {
    void *user;                 /* Rust callback state */
    /* Called once per iteration; return 0 to stop the solve (User_Requested_Stop). */
    int (*keep_going)(void *user, int iteration);
    int iterations;             /* last iteration count Ipopt reported (written by the shim) */
} plan_context;

/* One Ipopt option; kind selects which value field is used. */
enum plan_option_kind { PLAN_OPTION_STR = 0, PLAN_OPTION_INT = 1, PLAN_OPTION_NUM = 2 };
typedef struct plan_option {
    const char *name;
    int kind;
    const char *str_value;
    int int_value;
    double num_value;
} plan_option;

/* The NLP: sizes, bounds and the Rust callbacks. */
typedef struct plan_nlp {
    int n, m, nnz_jac, nnz_hess;
    const double *x_lower, *x_upper, *g_lower, *g_upper;
    Eval_F_CB eval_f;
    Eval_Grad_F_CB eval_grad_f;
    Eval_G_CB eval_g;
    Eval_Jac_G_CB eval_jac_g;
    Eval_H_CB eval_h;
} plan_nlp;

/* Outcomes of plan_solve other than a finished IpoptSolve call. */
enum plan_shim_result {
    PLAN_SHIM_SOLVED = 0,          /* IpoptSolve ran; *status holds its ApplicationReturnStatus */
    PLAN_SHIM_CREATE_FAILED = -1,  /* CreateIpoptProblem returned NULL */
    PLAN_SHIM_OPTION_REJECTED = -2, /* *rejected_option: index of the option Ipopt refused
                                      (-1, -2: the fixed option_file_name, sb) */
    PLAN_SHIM_RESTORE_FAILED = -3  /* standard output could not be restored after a redirection;
                                      *status is valid only if the solve ran */
};

/* Create the problem, set sb=yes, option_file_name="" and the given options, install the
 * iteration-recording intermediate callback, run IpoptSolve with standard output pointed at
 * standard error (so Ipopt's log can never mix with a CSV on stdout), free the problem.
 * x holds the starting point on entry and the solution on return. */
int plan_solve(const plan_nlp *nlp, const plan_option *options, int n_options,
               double *x, double *objective, plan_context *context,
               int *status, int *rejected_option);

/* The sizes and a few offsets of the structs above, for the Rust side's layout test:
 * plan_context (size, iterations), plan_option (size, num_value), plan_nlp (size, eval_f, eval_h). */
#define PLAN_ABI_LAYOUT_LEN 7
void plan_abi_layout(size_t out[PLAN_ABI_LAYOUT_LEN]);

#endif
