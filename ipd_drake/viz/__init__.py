"""Visualization of finished results: Meshcat replays and static HTML. Nothing imports it but
the command line, domains' replay functions, scripts and notebooks."""
