"""The paper's Domain III: pouring with a Sawyer on implicit manifolds."""
