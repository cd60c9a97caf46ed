//! The symbolic core: a hash-consed scalar expression DAG.
