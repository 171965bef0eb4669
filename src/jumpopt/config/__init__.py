"""The config: the YAML schema as typed dataclasses, loading and validation (one source of defaults), the
design-quantity table, the config reference, the IPOPT/FATROP option tables. Imports: collocation (its scheme
and solver names) only.
"""

from jumpopt.config.schema import Config, ConfigError, dump_config, load_config, load_config_dict

__all__ = ["Config", "ConfigError", "dump_config", "load_config", "load_config_dict"]
