# Objects of the library's 'quick' set: three generated stand-ins the oracle lifts at 29 of 30 yaws.
set: quick
