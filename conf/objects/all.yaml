# Objects of the library's 'all' set: the paper's 27, the 16 real ContactDB objects and the 11 generated others.
set: all
