"""Applications on top of the library: the command line, the demo and the paper's figures.

The library (everything outside this package) never imports matplotlib."""
