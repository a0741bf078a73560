from kite_env._config import configs_dir
