"""``POST /v1/simulations``: the Hertzian simulator behind a bounded request."""
