"""Reporting on finished runs: the thesis tables (`report`, `tables`, `cells`), their figures
(`figures`), trained runs scored under new conditions (`robustness`), and `demo`."""
