"""Replaying recorded trials: a recording's timeline, two of them aligned at an event and
compared, and a comparison drawn for slides. No web code: the replay page drives this."""
