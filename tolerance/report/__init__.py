"""Reports: the campaign report (`tolerance report`) and the paper's figures (`tolerance paper`).

figures.py / paper_figures.py draw (data in, Figure out), page.py fills the HTML templates,
build.py and paper.py read or compute the data and write a folder (publish.py).
"""
