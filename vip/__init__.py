

import os as _os

# MLflow draws a progress bar on stderr for every artifact download (each model load, each cell's
# per-trial file): hundreds per sweep, and they bury the one-line errors. Off unless asked for.
_os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
