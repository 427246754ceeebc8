"""`dic study`: a grid of experiment points (the product of a study file's axes) run on a Dask cluster, each
point stored as it finishes, the table and figures with the models' predictions beside the measurements."""
