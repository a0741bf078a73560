"""Built-in configurations of kite_env (designs, flows, benchmark suites, training), shipped as package data."""
