"""The HTTP layer: routers (one module per resource), dependencies, errors, middleware."""
