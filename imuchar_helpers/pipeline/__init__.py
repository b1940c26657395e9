"""The report build: the make plan, chapter execution (papermill, nbconvert), metrics merge, front page and PDF."""
