"""Layer 5, the lifelong loop: tasks in, plan, command, step, observe, metrics out."""
