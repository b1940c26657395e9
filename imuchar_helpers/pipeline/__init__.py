"""The report build: the make plan, chapter execution (papermill, nbconvert), metrics merge, the front page and the PDF."""
