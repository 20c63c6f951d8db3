//! UAV dynamics (11)–(12), tracking controller (15), references.
