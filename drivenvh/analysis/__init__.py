"""Linear analyses of an assembled model: modes, transmissibility, Campbell table, rattle on-set threshold."""
