"""Trial logs: MCAP files of JSON messages, written, read, decoded and checked; robots' bags imported.

The log package does not import the simulator (paperviz.sim): what an import needs of a
trial's set-up (a calibration) is passed in by its caller.

- schema: the format: topics, their JSON schemas, the metadata record; time helpers.
- writer: `LogWriter`, one log written as `<path>.partial` and renamed when closed.
- messages: message builders shared by the trial recorder and the bag import.
- recorder: `TrialRecorder`, a trial's frames and result as messages of the format.
- records: the MCAP file structure read defensively (records, chunks, summary, a scan).
- reader: `LogReader`: a log's summary, time ranges and seeking, from its indexes.
- payload: checked access to a message's payload; `MessageError`.
- images: encoded images judged by their headers (format, declared size) before decoding.
- decode: one decoder and one frozen result type per topic; `decode`, `check_message`, `state_at`.
- series: a time range of one topic as JSON-ready columns.
- sessions: `summarize`, what a recording is in a line (for listing many files).
- limits: the budgets a file may make paperviz spend; errors: `LogError`, `BagImportError`.
- ros2/: rosbag2 MCAP files (profile `ros2`) read and imported as paperviz logs.
"""
