"""Tools: baseline policies, evaluation, figures and the swarm-land command line."""
