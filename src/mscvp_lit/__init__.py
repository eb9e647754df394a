"""mscvp_lit: MSCVP-MVSNet in PyTorch Lightning + Hydra."""

from mscvp_lit.config.resolvers import register_resolvers
from mscvp_lit.config.schema import register_schema

__version__ = "0.1.0"

# conf/main.yaml starts from the typed schema, so it must be known wherever the config is composed
register_schema()
register_resolvers()
