"""Running a pipeline.Job in the UI: one stage per timer tick, so Blender redraws between
stages, with a progress bar and a status-bar text. The Generate operator's modal()
only routes events here (timer -> tick, Esc -> cancel)."""

from .pipeline import STAGES


class ModalJob:
    def __init__(self, job, window_manager, workspace):
        self.job = job
        self._wm = window_manager
        self._workspace = workspace
        self._active = False

    def begin(self):
        self._wm.progress_begin(0, len(STAGES))
        self._active = True
        self._show()

    def status_text(self):
        return (f"Music to Dance: {self.job.stage} ({self.job.step + 1}/{len(STAGES)}) "
                "- Esc to cancel")

    def _show(self):
        self._wm.progress_update(self.job.step)
        if self._workspace is not None:
            self._workspace.status_text_set(self.status_text())

    def tick(self, context):
        """Run the next stage; True once the job is done. On an error the job has been
        cancelled (nothing left half-made) and the progress display is gone."""
        try:
            self.job.run_next(context)
        except BaseException:
            self.end()
            raise
        if self.job.done:
            self.end()
            return True
        self._show()
        return False

    def cancel(self):
        self.job.cancel()
        self.end()

    def end(self):
        if not self._active:
            return
        self._active = False
        self._wm.progress_end()
        if self._workspace is not None:
            self._workspace.status_text_set(None)
