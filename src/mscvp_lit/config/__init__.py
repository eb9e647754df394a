"""The configuration: composing, checking and instantiating it (``compose``), the typed top level
(``schema``), value type checks (``types``) and the config files' resolvers (``resolvers``). Empty itself,
so that registering the schema and resolvers at import does not load Hydra."""
