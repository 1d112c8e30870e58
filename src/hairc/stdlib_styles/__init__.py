"""The standard library of .hair styles (`stdlib:NAME`)."""
