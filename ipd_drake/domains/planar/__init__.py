"""The paper's Domain II: a holonomic planar agent on explicit manifolds."""
