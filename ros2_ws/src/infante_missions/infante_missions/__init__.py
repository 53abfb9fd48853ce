"""infante_missions: scenarios, the stack runner, closed-loop runs, metrics, reports, Monte Carlo."""
