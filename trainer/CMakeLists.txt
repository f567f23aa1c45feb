# The trainer in three layers, each a library; dependencies point down only:
#   distributed/  coordinator, leases, path schedule, table sync, checkpoints
#   policies/     policies by name, learned-table and rollout policies, evaluation,
#                 rule tuning, greedy checks and the convergence test
#   learning/     the learning problem, aggregation, value table, learners, look-ahead,
#                 decision memo, exact DP, training configuration, table files
# distributed/ and policies/ build on learning/; learning/ on common/ (the rules
# among it); distributed/ also on transport/.
add_subdirectory(learning)
add_subdirectory(policies)
add_subdirectory(distributed)
