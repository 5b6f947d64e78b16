# Objects of the library's 'generated' set: the 11 generated others plus the 16 generated stand-ins.
set: generated
