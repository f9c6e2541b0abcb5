"""What comes in and goes out as files and messages: scenario files, world data, robot logs.

Owns scenario files and their ``expect:`` blocks, the world-data readers, image headers and
decoding, feature extraction from raw data, sensor streams, ROS bags (read and written), cycle
records as data, ground truth and data coverage.

May import: every layer below it (:mod:`sfxeh.common` to :mod:`sfxeh.handling`).
"""
