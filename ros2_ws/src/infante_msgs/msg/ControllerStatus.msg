# Health and internals of one controller step, published every control period.
std_msgs/Header header            # stamp: sim time of the step
string controller                 # "mpc" or "gs"
string mode                       # "tracking", "hold_plan" (shifted plan), "reinitialized" (cold start), "safe"
string solver_status              # e.g. OSQP's status string; "n/a" for the gain schedule
float64 solve_time_us             # wall time of the update and solve of this step [us]
int32 iterations                  # solver iterations of this step (0 where it does not apply)
float64 scheduled_speed_mps       # forward speed the model / gains were scheduled on [m/s]
uint32 active_constraints         # number of inequality rows active at the solution
float64 max_slack                 # largest soft-constraint violation in the plan [rad or rad/s]
bool bow_saturated                # a fin command hit its deflection or rate limit this step
bool stern_saturated
bool rudder_saturated
uint32 rejected_inputs            # total input messages rejected since start (non-finite, stale, ...)
string fault_reason               # empty when healthy; otherwise a human-readable reason
uint32 late_steps                 # steps that acted on a measurement older than one control period
float64 input_age_s               # node's clock minus the stamp of the measurement this step acted on [s]
