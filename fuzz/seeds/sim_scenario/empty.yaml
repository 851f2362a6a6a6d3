# empty scenario
