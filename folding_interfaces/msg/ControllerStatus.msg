# State of the arm controller (real or fake), published on every change.

builtin_interfaces/Time stamp
string state      # "idle", "executing", "holding", "rejected" or "done"
string message    # reason for a rejection or what the controller is doing
