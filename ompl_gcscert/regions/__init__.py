"""Region layer: region libraries (interface graph, files), their audit, the IRIS-ZO-style generator."""
