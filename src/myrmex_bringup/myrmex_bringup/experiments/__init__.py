"""The paper's experiments (Sections V and VI) as commands that write a bag, a plot and metrics."""
