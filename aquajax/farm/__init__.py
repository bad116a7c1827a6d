"""The farm loop: weighing records (``records``), calibration of the growth model to them
(``calibrate``), learning from a farm's records (``online``) and simulated farm records
(``farmsim``)."""
