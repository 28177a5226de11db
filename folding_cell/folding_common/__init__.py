"""What every node of the cell shares: parameter specs and the node runner."""
